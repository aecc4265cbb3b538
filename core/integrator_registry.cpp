// The one registry of integrators (core/radiance_integrator.h): a new
// integrator is one more case here and one more name in
// core/integrator_name.h, nothing else in the renderer changes.
#include <memory>

#include "core/flat_integrator.h"
#include "core/path_integrator.h"
#include "core/radiance_integrator.h"
#include "core/whitted_integrator.h"
#include "core/world.h"

namespace rt {

std::unique_ptr<RadianceIntegrator> make_integrator(const World& world, const RenderOptions& options) {
  switch (world.scene().integrator) {
    case Integrator::whitted: return std::make_unique<WhittedIntegrator>(world, options);
    case Integrator::flat: return std::make_unique<FlatIntegrator>(world);
    case Integrator::path: return std::make_unique<PathIntegrator>(world, options);
  }
  return std::make_unique<WhittedIntegrator>(world, options);  // unreachable: every enumerator has a case
}

}  // namespace rt
