// World: the composition of its parts. The scene's records are prepared in
// world_records.cpp, the acceleration structures built in world_tree.cpp,
// and the queries answered in world_queries.cpp.
#include "core/accel/world.h"

#include <glm/geometric.hpp>

namespace rt {

bool lanes::avx2_available() { return __builtin_cpu_supports("avx2") != 0; }
bool lanes::avx512_available() {
  return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512dq") != 0;
}

World::World(const Scene& scene, Mode mode, TriangleBvh::Layout layout) : scene_(scene) {
  const bool packets = mode != Mode::tree && packet_cost(scene) <= kPacketMaxCost;
  const bool wide = (mode == Mode::best || mode == Mode::packets8) && lanes::avx2_available();
  wide_ = packets && wide;
  wide16_ = wide_ && mode == Mode::best && lanes::avx512_available();
  const Bounded bounded = prepare_records(packets);
  build_tree(bounded);
  tree_wide_ = !packets && wide;
  if (tree_wide_) build_tree_view();
  prepare_triangles(layout);
  triangle_packets_ = mode != Mode::tree && !instances_.empty();
  triangle_wide_ = triangle_packets_ && wide;
  triangle_wide16_ = triangle_wide_ && mode == Mode::best && lanes::avx512_available();
  lights_ = scene.lights;
  for (Light& l : lights_) l.direction = glm::normalize(l.direction);
  light_set_ = std::make_unique<const LightSet>(scene, lights_);
}

}  // namespace rt
