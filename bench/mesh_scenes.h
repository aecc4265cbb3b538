#pragma once
// The generated mesh scenes of rt-bench (issue 11 item 7), built as rt::Scene
// in memory: a 1M-triangle scene is ~150 MB as course text, so nothing of it
// is committed, and no decoder time is in the build figures.
//
// mesh-100k / mesh-1m: a closed, bumpy "asteroid" (a cube-sphere displaced by
// a fixed sum of sinusoids) standing on a ground plane beside a mirror
// ellipsoid (so reflected rays reach the mesh from odd directions), lit by a
// directional and a point light. Deterministic: no random numbers at all.

#include <memory>

#include "core/geometry/mesh.h"
#include "core/scene/scene.h"

namespace rt::bench {

// The asteroid mesh: each cube face an n x n grid of quads, two triangles a
// quad, 12 n^2 triangles; vertices shared (welded on the cube's integer
// lattice, so seams have bit-identical positions), triangles wound outwards.
// Radius about 2 around the origin. n >= 1.
[[nodiscard]] std::shared_ptr<const Mesh> asteroid_mesh(int n);

// n for a mesh of about `triangles` triangles (at least that many).
[[nodiscard]] int asteroid_grid_for(long triangles);

// The asteroid scene (800x600, Whitted, depth 5) around asteroid_mesh(n).
[[nodiscard]] Scene asteroid_scene(int n);

// The course's practice5_dragon_10k (a path-traced Cornell box lit only by
// an emitting ceiling panel) made a Whitted scene for the Whitted rows and
// the recorded rays: 1 sample, a point light just under the panel, a little
// ambient. Geometry, camera and size as the course wrote them.
[[nodiscard]] Scene whitted_dragon(Scene course);

}  // namespace rt::bench
