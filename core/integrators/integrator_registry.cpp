// The one registry of integrators (core/integrators/radiance_integrator.h): a new
// integrator is one more case here and one more row of
// core/integrators/integrator_traits.h, nothing else in the renderer changes.
#include <memory>

#include "core/integrators/flat_integrator.h"
#include "core/integrators/path_integrator.h"
#include "core/integrators/radiance_integrator.h"
#include "core/integrators/whitted_integrator.h"
#include "core/accel/world.h"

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
