#pragma once
// n rays as arrays, one per coordinate (structure of arrays): what a packet
// test loads lane by lane, with no transpose of 24-byte Rays. The integrator
// writes its shadow rays this way, from the lanes that computed them.

namespace rt {

struct RayArrays {
  const float* origin[3] = {nullptr, nullptr, nullptr};     // origin x, y, z of ray i at [i]
  const float* direction[3] = {nullptr, nullptr, nullptr};  // unit direction likewise
};

}  // namespace rt
