// World: the composition of its parts. The scene's records are prepared in
// world_records.cpp, the acceleration structures built in world_tree.cpp,
// and the queries answered in world_queries.cpp.
#include "core/world.h"

#include <glm/geometric.hpp>

namespace rt {

bool lanes::avx2_available() { return __builtin_cpu_supports("avx2") != 0; }

World::World(const Scene& scene, Mode mode, TriangleBvh::Layout layout) : scene_(scene) {
  const bool packets = mode != Mode::tree && packet_cost(scene) <= kPacketMaxCost;
  wide_ = packets && mode == Mode::best && lanes::avx2_available();
  const Bounded bounded = prepare_records(packets);
  build_tree(bounded);
  tree_wide_ = !packets && mode == Mode::best && lanes::avx2_available();
  if (tree_wide_) build_tree_view();
  prepare_triangles(layout);
  triangle_packets_ = mode != Mode::tree && !instances_.empty();
  triangle_wide_ = triangle_packets_ && mode == Mode::best && lanes::avx2_available();
  lights_ = scene.lights;
  for (Light& l : lights_) l.direction = glm::normalize(l.direction);
}

}  // namespace rt
