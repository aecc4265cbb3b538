#include "core/render/pass_schedule.h"

#include <algorithm>

namespace rt {

std::vector<int> pass_schedule(int samples) {
  samples = std::max(1, samples);
  std::vector<int> done;
  // long long: 4 * k never overflows before it passes any int `samples`.
  for (long long k = 1; k < samples; k *= 4) done.push_back(static_cast<int>(k));
  done.push_back(samples);
  return done;
}

}  // namespace rt
