// Small scenes whose answer is known by hand: lighting, optics, the normals
// of each shape, shadow-ray range, and how RAY_DEPTH counts rays.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include <gtest/gtest.h>

#include "core/render/camera_rays.h"
#include "core/image/image.h"
#include "core/integrators/whitted_integrator.h"
#include "core/materials/optics.h"
#include "core/accel/world.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

// Camera at the origin looking down -z with a 90 degree horizontal view.
Scene base_scene(int w, int h) {
  Scene s;
  s.width = w;
  s.height = h;
  s.camera.position = {0.0f, 0.0f, 0.0f};
  s.camera.right = {1.0f, 0.0f, 0.0f};
  s.camera.up = {0.0f, 1.0f, 0.0f};
  s.camera.forward = {0.0f, 0.0f, -1.0f};
  s.camera.fov_x = kPi / 2.0f;
  s.integrator = Integrator::whitted;
  return s;
}

Object make_object(ShapeType shape, glm::vec3 size, glm::vec3 position, glm::vec3 color = glm::vec3(1.0f),
                   Material material = Material::diffuse) {
  Object o;
  o.shape = shape;
  o.size = size;
  o.position = position;
  o.color = color;
  o.material = material;
  return o;
}

Light directional(glm::vec3 towards_light, glm::vec3 intensity) {
  Light l;
  l.type = LightType::directional;
  l.direction = towards_light;
  l.intensity = intensity;
  return l;
}

Light point_light(glm::vec3 position, glm::vec3 intensity, glm::vec3 attenuation) {
  Light l;
  l.type = LightType::point;
  l.position = position;
  l.intensity = intensity;
  l.attenuation = attenuation;
  return l;
}

void expect_near_vec3(const glm::vec3& actual, const glm::vec3& expected, float tol, const std::string& what) {
  EXPECT_NEAR(actual.x, expected.x, tol) << what << ".x, actual " << str(actual) << " expected " << str(expected);
  EXPECT_NEAR(actual.y, expected.y, tol) << what << ".y, actual " << str(actual) << " expected " << str(expected);
  EXPECT_NEAR(actual.z, expected.z, tol) << what << ".z, actual " << str(actual) << " expected " << str(expected);
}

glm::vec3 pixel(const HdrImage& img, int x, int y) {
  const float* p = &img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3];
  return {p[0], p[1], p[2]};
}

TEST(CameraRays, pixel_centres_follow_the_spec) {
  // W=4, H=2, fov_x=90 deg: tan_x = 1, tan_y = 0.5. Pixel (0, 0) centre:
  // X = (2*0.5/4 - 1) * 1 = -0.75, Y = -(2*0.5/2 - 1) * 0.5 = 0.25.
  const Scene s = base_scene(4, 2);
  const CameraRays cam(s);
  expect_near_vec3(cam.at(0, 0).direction, glm::normalize(glm::vec3(-0.75f, 0.25f, -1.0f)), 1e-6f, "(0,0)");
  expect_near_vec3(cam.at(3, 1).direction, glm::normalize(glm::vec3(0.75f, -0.25f, -1.0f)), 1e-6f, "(3,1)");
  expect_near_vec3(cam.at(0, 0).origin, s.camera.position, 0.0f, "origin");
}

// A sphere of colour 0.5, radius 1, at distance 5, lit by a directional light
// of intensity 1 from straight behind the camera, no ambient. The centre
// pixel's ray hits at (0, 0, -4) with N = L = +z: radiance 0.5 * 1 * 1 = 0.5.
TEST(Lighting, diffuse_sphere_centre_pixel_is_colour_times_intensity) {
  Scene s = base_scene(33, 33);
  s.objects.push_back(make_object(ShapeType::ellipsoid, glm::vec3(1.0f), {0.0f, 0.0f, -5.0f}, glm::vec3(0.5f)));
  s.lights.push_back(directional({0.0f, 0.0f, 1.0f}, glm::vec3(1.0f)));
  const HdrImage img = render_hdr(s, 1);

  const glm::vec3 centre = pixel(img, 16, 16);
  expect_near_vec3(centre, glm::vec3(0.5f), 1e-6f, "centre radiance");
  // It is the brightest pixel: every other pixel sees the sphere at an angle.
  const float brightest = *std::max_element(img.rgb.begin(), img.rgb.end());
  EXPECT_EQ(brightest, centre.x);

  // ACES(0.5) = 0.5 (2.51*0.5 + 0.03) / (0.5 (2.43*0.5 + 0.59) + 0.14) = 0.6425 / 1.0425
  // = 0.61631; ^(1/2.2) = 0.80252; * 255 = 204.6 -> 205.
  const Image8 out = to_8bit(img, Integrator::whitted);
  const std::size_t c = (16u * 33u + 16u) * 3u;
  EXPECT_EQ(out.rgb[c], 205);
  EXPECT_EQ(out.rgb[c + 1], 205);
  EXPECT_EQ(out.rgb[c + 2], 205);
}

// Every pixel against the Lambert law evaluated in double precision, with the
// light at an angle so the cosine varies across the sphere.
TEST(Lighting, diffuse_sphere_follows_lambert_everywhere) {
  Scene s = base_scene(41, 31);
  const glm::dvec3 centre(0.3, -0.2, -5.0);
  const double radius = 1.3;
  const glm::dvec3 l = glm::normalize(glm::dvec3(1.0, 2.0, 2.0));
  s.objects.push_back(make_object(ShapeType::ellipsoid, glm::vec3(static_cast<float>(radius)),
                                  glm::vec3(centre), {0.8f, 0.5f, 0.25f}));
  s.lights.push_back(directional(glm::vec3(l), {1.0f, 2.0f, 0.5f}));
  s.ambient = {0.1f, 0.0f, 0.2f};
  s.background = {0.0f, 0.0f, 0.0f};
  const HdrImage img = render_hdr(s, 2);

  const CameraRays cam(s);
  int hits = 0;
  for (int y = 0; y < s.height; ++y) {
    for (int x = 0; x < s.width; ++x) {
      const glm::dvec3 d(cam.at(x, y).direction);
      // |t d - c|^2 = r^2 with |d| = 1: t^2 - 2 t (d.c) + |c|^2 - r^2 = 0.
      const double b = glm::dot(d, centre);
      const double disc = b * b - (glm::dot(centre, centre) - radius * radius);
      if (std::abs(disc) < 1e-3) continue;  // silhouette: float may decide the hit either way
      glm::dvec3 expected(0.0);
      if (disc > 0.0) {
        ++hits;
        const glm::dvec3 n = glm::normalize((b - std::sqrt(disc)) * d - centre);
        const double lambert = std::max(0.0, glm::dot(n, l));
        expected = glm::dvec3(0.8, 0.5, 0.25) * (glm::dvec3(0.1, 0.0, 0.2) + glm::dvec3(1.0, 2.0, 0.5) * lambert);
      }
      expect_near_vec3(pixel(img, x, y), glm::vec3(expected), 2e-5f,
                       "pixel " + std::to_string(x) + "," + std::to_string(y));
      if (HasFailure()) return;  // one pixel tells the story
    }
  }
  EXPECT_GT(hits, 80);  // the sphere covers ~8 % of the 1271 pixels
}

// Point light at the camera: R = 4 to the hit point, so the intensity is
// divided by c0 + c1 R + c2 R^2 = 1 + 0.5*4 + 0.25*16 = 7.
TEST(Lighting, point_light_attenuation) {
  Scene s = base_scene(1, 1);  // the only pixel's ray is exactly the forward axis
  s.objects.push_back(make_object(ShapeType::ellipsoid, glm::vec3(1.0f), {0.0f, 0.0f, -5.0f}, glm::vec3(0.5f)));
  s.lights.push_back(point_light({0.0f, 0.0f, 0.0f}, {1.0f, 2.0f, 4.0f}, {1.0f, 0.5f, 0.25f}));
  s.ambient = glm::vec3(0.1f);
  const HdrImage img = render_hdr(s, 1);
  expect_near_vec3(pixel(img, 0, 0), 0.5f * (glm::vec3(0.1f) + glm::vec3(1.0f, 2.0f, 4.0f) / 7.0f), 1e-6f,
                   "radiance");
}

TEST(Optics, schlick_at_normal_incidence_is_r0) {
  const std::pair<float, float> media[] = {{1.0f, 1.5f}, {1.5f, 1.0f}, {1.0f, 1.333f}, {1.0f, 2.417f}, {1.2f, 1.2f}};
  for (const auto& [n1, n2] : media) {
    const double r0 = ((double(n1) - n2) / (double(n1) + n2)) * ((double(n1) - n2) / (double(n1) + n2));
    EXPECT_NEAR(optics::schlick(1.0f, n1, n2), r0, 1e-7) << n1 << " -> " << n2;
    // Grazing: everything is reflected.
    EXPECT_NEAR(optics::schlick(0.0f, n1, n2), 1.0, 1e-7) << n1 << " -> " << n2;
    // In between: R0 + (1 - R0) (1 - cos)^5.
    EXPECT_NEAR(optics::schlick(0.5f, n1, n2), r0 + (1.0 - r0) / 32.0, 1e-6) << n1 << " -> " << n2;
  }
  EXPECT_NEAR(optics::schlick(1.0f, 1.0f, 1.5f), 0.04, 1e-7);
}

// d arriving at angle theta (from the normal) onto the surface y = 0, n = +y.
glm::vec3 incoming(double theta) {
  return glm::vec3(static_cast<float>(std::sin(theta)), static_cast<float>(-std::cos(theta)), 0.0f);
}

TEST(Optics, total_internal_reflection_past_the_critical_angle) {
  const glm::vec3 n(0.0f, 1.0f, 0.0f);
  const double eta = 1.5;  // from glass (1.5) into air (1)
  const double critical = std::asin(1.0 / eta);  // 41.81 degrees
  const double half_degree = 0.5 * std::numbers::pi / 180.0;

  EXPECT_TRUE(optics::refract(incoming(critical + half_degree), n, 1.5f).total_internal);
  EXPECT_TRUE(optics::refract(incoming(1.5), n, 1.5f).total_internal);

  for (const double theta : {0.0, 0.3, critical - half_degree}) {
    const optics::Refraction r = optics::refract(incoming(theta), n, 1.5f);
    ASSERT_FALSE(r.total_internal) << "theta " << theta;
    EXPECT_NEAR(r.cos_theta1, std::cos(theta), 1e-6);
    // Snell: sin(theta2) = eta sin(theta1), on the far side, in the plane of incidence.
    const double sin2 = eta * std::sin(theta);
    EXPECT_NEAR(glm::length(r.direction), 1.0, 1e-6);
    EXPECT_NEAR(r.direction.x, sin2, 1e-5) << "theta " << theta;
    EXPECT_NEAR(r.direction.y, -std::sqrt(1.0 - sin2 * sin2), 1e-5) << "theta " << theta;
    EXPECT_EQ(r.direction.z, 0.0f);
  }
}

TEST(Optics, entering_a_denser_medium_never_reflects_totally) {
  const glm::vec3 n(0.0f, 1.0f, 0.0f);
  for (const double theta : {0.0, 0.7, 1.2, 1.56}) {
    const optics::Refraction r = optics::refract(incoming(theta), n, 1.0f / 1.5f);
    ASSERT_FALSE(r.total_internal) << "theta " << theta;
    EXPECT_NEAR(r.direction.x, std::sin(theta) / 1.5, 1e-5) << "theta " << theta;
  }
}

TEST(Optics, reflect_mirrors_about_the_normal) {
  const glm::vec3 d = glm::normalize(glm::vec3(1.0f, -2.0f, 0.5f));
  const glm::vec3 r = optics::reflect(d, {0.0f, 1.0f, 0.0f});
  expect_near_vec3(r, {d.x, -d.y, d.z}, 1e-7f, "reflected");
}

// A box with half sizes (1, 2, 3), rotated about an oblique axis: the normal
// of each face is the rotated face axis, wherever on the face the ray lands.
TEST(Normals, rotated_scaled_box_normal_is_the_rotated_axis) {
  const glm::vec3 size(1.0f, 2.0f, 3.0f);
  const glm::vec3 position(1.0f, -2.0f, 3.0f);
  const glm::quat q = glm::angleAxis(0.9f, glm::normalize(glm::vec3(1.0f, 2.0f, 3.0f)));
  Scene s = base_scene(1, 1);
  Object box = make_object(ShapeType::box, size, position);
  box.rotation = q;
  s.objects.push_back(box);
  const World world(s);

  for (int axis = 0; axis < 3; ++axis) {
    for (const float sign : {1.0f, -1.0f}) {
      glm::vec3 a(0.0f);
      a[axis] = sign;
      const glm::vec3 world_normal = q * a;
      // On the face: the face coordinate is +-size, the others anywhere inside;
      // 0.95 puts the point near a corner, where P/S (not P) must pick the face.
      for (const float f : {0.0f, 0.4f, -0.95f, 0.95f}) {
        glm::vec3 local = a * size;
        local[(axis + 1) % 3] = f * size[(axis + 1) % 3];
        local[(axis + 2) % 3] = -0.7f * f * size[(axis + 2) % 3];
        if (f == 0.95f) local[(axis + 2) % 3] = 0.97f * size[(axis + 2) % 3];
        const glm::vec3 p = position + q * local;
        // Straight at the face, and obliquely (tilted towards the face centre).
        const glm::vec3 tilt = glm::normalize(q * (a * size - local) + 1e-6f * world_normal);
        for (const glm::vec3 dir : {-world_normal, glm::normalize(-world_normal + 0.3f * tilt)}) {
          const Ray ray{p - 4.0f * dir, dir};
          const auto hit = world.intersect(ray);
          const std::string what = "face " + std::to_string(axis) + (sign > 0 ? "+" : "-") + " at " + str(local);
          ASSERT_TRUE(hit) << what;
          EXPECT_FALSE(hit->inside) << what;
          EXPECT_NEAR(hit->t, 4.0f, 1e-4f) << what;
          expect_near_vec3(hit->point, p, 1e-4f, what + " point");
          expect_near_vec3(hit->normal, world_normal, 1e-5f, what + " normal");
        }
      }
    }
  }
}

TEST(Normals, box_hit_from_inside_is_flipped) {
  Scene s = base_scene(1, 1);
  Object box = make_object(ShapeType::box, {1.0f, 2.0f, 3.0f}, {0.0f, 0.0f, 0.0f});
  box.rotation = glm::angleAxis(kPi / 2.0f, glm::vec3(0.0f, 0.0f, 1.0f));  // local x -> world y
  s.objects.push_back(box);
  const World world(s);
  // From the centre going +y leaves through the local +x face, 1 away.
  const auto hit = world.intersect(Ray{{0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}});
  ASSERT_TRUE(hit);
  EXPECT_TRUE(hit->inside);
  EXPECT_NEAR(hit->t, 1.0f, 1e-5f);
  expect_near_vec3(hit->normal, {0.0f, -1.0f, 0.0f}, 1e-6f, "normal facing the ray");
}

// Ellipsoid normal = P / R^2 normalised (in object space, then rotated):
// not P normalised, which these points tell apart.
TEST(Normals, ellipsoid_normal_is_p_over_r_squared) {
  const glm::vec3 radii(1.0f, 2.0f, 3.0f);
  const glm::vec3 position(0.5f, -1.0f, 2.0f);
  for (const glm::quat q : {glm::quat(1.0f, 0.0f, 0.0f, 0.0f),
                            glm::angleAxis(1.1f, glm::normalize(glm::vec3(-1.0f, 0.5f, 2.0f)))}) {
    Scene s = base_scene(1, 1);
    Object e = make_object(ShapeType::ellipsoid, radii, position);
    e.rotation = q;
    s.objects.push_back(e);
    const World world(s);
    for (const glm::vec3 u : {glm::vec3(1.0f, 1.0f, 1.0f), glm::vec3(-1.0f, 0.3f, 2.0f), glm::vec3(0.2f, -1.0f, -0.5f),
                              glm::vec3(0.0f, 0.0f, 1.0f)}) {
      const glm::vec3 local = radii * glm::normalize(u);  // on the surface
      const glm::vec3 n_local = glm::normalize(local / (radii * radii));
      if (u.x != 0.0f) {
        ASSERT_LT(glm::dot(n_local, glm::normalize(local)), 0.99f) << "a point that discriminates";
      }
      const glm::vec3 p = position + q * local;
      const glm::vec3 n = q * n_local;
      // Along the normal the tangent plane keeps the rest of the ellipsoid behind p.
      const auto hit = world.intersect(Ray{p + 5.0f * n, -n});
      const std::string what = "u " + str(u);
      ASSERT_TRUE(hit) << what;
      EXPECT_FALSE(hit->inside) << what;
      expect_near_vec3(hit->point, p, 1e-4f, what + " point");
      expect_near_vec3(hit->normal, n, 1e-5f, what + " normal");
    }
  }
}

TEST(Normals, plane_hit_from_behind_is_inside_and_flipped) {
  Scene s = base_scene(1, 1);
  s.objects.push_back(make_object(ShapeType::plane, {0.0f, 2.0f, 0.0f}, {0.0f, 1.0f, 0.0f}));  // any length
  const World world(s);

  const auto behind = world.intersect(Ray{{0.3f, -1.0f, 0.2f}, {0.0f, 1.0f, 0.0f}});
  ASSERT_TRUE(behind);
  EXPECT_TRUE(behind->inside);
  EXPECT_NEAR(behind->t, 2.0f, 1e-6f);
  expect_near_vec3(behind->normal, {0.0f, -1.0f, 0.0f}, 0.0f, "normal from behind");

  const auto front = world.intersect(Ray{{0.3f, 3.0f, 0.2f}, glm::normalize(glm::vec3(0.2f, -1.0f, 0.0f))});
  ASSERT_TRUE(front);
  EXPECT_FALSE(front->inside);
  expect_near_vec3(front->normal, {0.0f, 1.0f, 0.0f}, 0.0f, "normal from the front");

  // Parallel rays miss.
  EXPECT_FALSE(world.intersect(Ray{{0.0f, 3.0f, 0.0f}, {1.0f, 0.0f, 0.0f}}));
}

TEST(Normals, rotated_plane_normal_is_rotated) {
  Scene s = base_scene(1, 1);
  Object plane = make_object(ShapeType::plane, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, -3.0f});
  plane.rotation = glm::angleAxis(kPi / 2.0f, glm::vec3(1.0f, 0.0f, 0.0f));  // +y -> +z
  s.objects.push_back(plane);
  const World world(s);
  const auto front = world.intersect(Ray{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}});
  ASSERT_TRUE(front);
  EXPECT_FALSE(front->inside);
  EXPECT_NEAR(front->t, 3.0f, 1e-5f);
  expect_near_vec3(front->normal, {0.0f, 0.0f, 1.0f}, 1e-6f, "normal");
  const auto back = world.intersect(Ray{{0.0f, 0.0f, -5.0f}, {0.0f, 0.0f, 1.0f}});
  ASSERT_TRUE(back);
  EXPECT_TRUE(back->inside);
  expect_near_vec3(back->normal, {0.0f, 0.0f, -1.0f}, 1e-6f, "normal from behind");
}

// The back of a plane is lit like its front: the flipped normal faces the light.
TEST(Lighting, back_of_a_plane_is_lit) {
  Scene s = base_scene(1, 1);
  s.camera.forward = {0.0f, 1.0f, 0.0f};  // looking up at the plane's underside
  s.camera.up = {0.0f, 0.0f, 1.0f};
  s.objects.push_back(make_object(ShapeType::plane, {0.0f, 1.0f, 0.0f}, {0.0f, 2.0f, 0.0f}, glm::vec3(0.5f)));
  s.lights.push_back(directional({0.0f, -1.0f, 0.0f}, glm::vec3(1.0f)));  // light below the plane
  const HdrImage img = render_hdr(s, 1);
  expect_near_vec3(pixel(img, 0, 0), glm::vec3(0.5f), 1e-6f, "underside radiance");
}

// A floor lit by a point light 2 above it; a ball beyond the light must not
// shadow it, a ball between must.
class ShadowRange : public ::testing::Test {
 protected:
  static Scene scene_with_ball(glm::vec3 ball) {
    Scene s = base_scene(1, 1);
    s.objects.push_back(make_object(ShapeType::plane, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 0.0f}));
    s.objects.push_back(make_object(ShapeType::ellipsoid, glm::vec3(0.5f), ball));
    s.lights.push_back(point_light(kLight, glm::vec3(1.0f), {1.0f, 0.0f, 0.0f}));
    return s;
  }
  static constexpr glm::vec3 kLight{0.0f, 2.0f, 0.0f};
  // From (0, 1, 1) down to the floor point (0, 0, 0), which sees the light straight above.
  const Ray camera_ray{{0.0f, 1.0f, 1.0f}, glm::normalize(glm::vec3(0.0f, -1.0f, -1.0f))};
};

TEST_F(ShadowRange, object_behind_a_point_light_does_not_shadow) {
  const Scene s = scene_with_ball({0.0f, 4.0f, 0.0f});  // spans y 3.5..4.5, beyond the light at 2
  const World world(s);
  const Ray shadow = spawn_ray({0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 1.0f, 0.0f});
  EXPECT_FALSE(world.occluded(shadow, 2.0f));
  EXPECT_TRUE(world.occluded(shadow, 10.0f));  // the ball is on the ray, only beyond t_max

  RenderOptions o;
  WhittedIntegrator integrator(world, o);
  // cos = 1, R = 2, attenuation 1: radiance = colour 1 * intensity 1.
  expect_near_vec3(integrator.li(camera_ray), glm::vec3(1.0f), 1e-6f, "lit floor");
}

TEST_F(ShadowRange, object_between_shadows) {
  const Scene s = scene_with_ball({0.0f, 1.0f, 0.0f});
  const World world(s);
  const Ray shadow = spawn_ray({0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 1.0f, 0.0f});
  EXPECT_TRUE(world.occluded(shadow, 2.0f));
  EXPECT_FALSE(world.occluded(shadow, 0.4f));  // stops before the ball (which starts at 0.5)

  RenderOptions o;
  WhittedIntegrator integrator(world, o);
  expect_near_vec3(integrator.li(camera_ray), glm::vec3(0.0f), 0.0f, "shadowed floor");
}

// A metallic plane facing the camera sends the ray straight back, past the
// camera, to a "lamp" behind it: a white diffuse ball lit by ambient light
// only, so it returns exactly the ambient colour. With RAY_DEPTH 1 only the
// camera ray is allowed and the reflected ray returns the depth-limit colour;
// with RAY_DEPTH 2 it reaches the lamp.
class DepthLimit : public ::testing::Test {
 protected:
  static constexpr glm::vec3 kBackground{0.2f, 0.4f, 0.8f};
  static constexpr glm::vec3 kAmbient{0.3f, 0.6f, 0.9f};
  static constexpr float kMirror = 0.5f;

  static Scene mirror_scene(int ray_depth, bool lamp, bool second_mirror = false) {
    Scene s = base_scene(1, 1);
    s.background = kBackground;
    s.ambient = kAmbient;
    s.ray_depth = ray_depth;
    s.objects.push_back(make_object(ShapeType::plane, {0.0f, 0.0f, 1.0f}, {0.0f, 0.0f, -5.0f},
                                    glm::vec3(kMirror), Material::metallic));
    if (lamp) s.objects.push_back(make_object(ShapeType::ellipsoid, glm::vec3(1.0f), {0.0f, 0.0f, 3.0f}));
    if (second_mirror) {  // behind the camera, facing it: the ray bounces for ever
      s.objects.push_back(make_object(ShapeType::plane, {0.0f, 0.0f, -1.0f}, {0.0f, 0.0f, 5.0f},
                                      glm::vec3(kMirror), Material::metallic));
    }
    return s;
  }

  static glm::vec3 trace(const Scene& s, DepthLimitColor limit, std::uint64_t* rays = nullptr) {
    const World world(s);
    RenderOptions o;
    o.depth_limit_color = limit;
    WhittedIntegrator integrator(world, o);
    const glm::vec3 c = integrator.li(Ray{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}});
    if (rays != nullptr) *rays = integrator.rays();
    return c;
  }
};

TEST_F(DepthLimit, depth_1_cuts_the_reflected_ray_to_the_background) {
  std::uint64_t rays = 0;
  expect_near_vec3(trace(mirror_scene(1, true), DepthLimitColor::background, &rays), kMirror * kBackground, 0.0f,
                   "radiance");
  EXPECT_EQ(rays, 1u);  // the camera ray only
}

TEST_F(DepthLimit, depth_1_cuts_to_black_when_asked) {
  expect_near_vec3(trace(mirror_scene(1, true), DepthLimitColor::black), glm::vec3(0.0f), 0.0f, "radiance");
}

TEST_F(DepthLimit, depth_2_lets_the_reflected_ray_through) {
  for (const auto limit : {DepthLimitColor::background, DepthLimitColor::black}) {
    std::uint64_t rays = 0;
    expect_near_vec3(trace(mirror_scene(2, true), limit, &rays), kMirror * kAmbient, 1e-7f, "radiance, lamp");
    EXPECT_EQ(rays, 2u);  // camera and reflected ray (no lights, so no shadow rays)
    // Without the lamp the reflected ray escapes: colour x background.
    expect_near_vec3(trace(mirror_scene(2, false), limit), kMirror * kBackground, 0.0f, "radiance, no lamp");
  }
}

// Between two mirrors every ray hits a mirror and the path is cut after
// exactly d rays: 0.5^d times the limit colour, d rays traced.
TEST_F(DepthLimit, counts_rays_not_bounces) {
  for (int d = 1; d <= 8; ++d) {
    std::uint64_t rays = 0;
    const glm::vec3 c = trace(mirror_scene(d, false, true), DepthLimitColor::background, &rays);
    const glm::vec3 expected = std::pow(kMirror, static_cast<float>(d)) * kBackground;  // exact in binary
    expect_near_vec3(c, expected, 0.0f, "depth " + std::to_string(d));
    EXPECT_EQ(rays, static_cast<std::uint64_t>(d)) << "depth " << d;
    expect_near_vec3(trace(mirror_scene(d, false, true), DepthLimitColor::black), glm::vec3(0.0f), 0.0f,
                     "black, depth " + std::to_string(d));
  }
}

// A glass half space seen head on: 4 % reflected (background), 96 %
// refracted into the glass, where the ray never hits anything again
// (background, tinted once on entry).
TEST(Dielectric, normal_incidence_mixes_reflection_and_tinted_refraction) {
  Scene s = base_scene(1, 1);
  s.background = glm::vec3(1.0f);
  s.ray_depth = 2;
  Object glass = make_object(ShapeType::plane, {0.0f, 0.0f, 1.0f}, {0.0f, 0.0f, -5.0f}, {1.0f, 0.5f, 0.25f},
                             Material::dielectric);
  glass.ior = 1.5f;
  s.objects.push_back(glass);
  const World world(s);
  RenderOptions o;
  WhittedIntegrator integrator(world, o);
  const glm::vec3 c = integrator.li(Ray{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}});
  expect_near_vec3(c, 0.04f + 0.96f * glm::vec3(1.0f, 0.5f, 0.25f), 1e-6f, "radiance");
}

TEST(ToneMapping, channel_encoding) {
  // Flat: round(255 v), clamped, NaN to 0.
  EXPECT_EQ(encode_channel(0.0f, Integrator::flat), 0);
  EXPECT_EQ(encode_channel(0.5f, Integrator::flat), 128);  // 127.5 rounds away from zero
  EXPECT_EQ(encode_channel(1.0f, Integrator::flat), 255);
  EXPECT_EQ(encode_channel(7.0f, Integrator::flat), 255);
  EXPECT_EQ(encode_channel(-1.0f, Integrator::flat), 0);
  EXPECT_EQ(encode_channel(std::nanf(""), Integrator::flat), 0);
  // Whitted: ACES clamps to 1 for large radiance, 0 stays 0.
  EXPECT_EQ(encode_channel(0.0f, Integrator::whitted), 0);
  EXPECT_EQ(encode_channel(1000.0f, Integrator::whitted), 255);
  EXPECT_EQ(encode_channel(std::nanf(""), Integrator::whitted), 0);
  EXPECT_NEAR(aces(1.0f), (2.51 + 0.03) / (2.43 + 0.59 + 0.14), 1e-6);
}

}  // namespace
}  // namespace rt::test
