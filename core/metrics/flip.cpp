#include "core/metrics/flip.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace rt {
namespace {

// Arithmetic is in float, as in the paper's reference implementation, so
// that the per-pixel values agree with it to float rounding.
constexpr float kPi = 3.14159265358979f;

// The paper's constants (section 4): colour exponent, the remapping's
// cut-off share and target, feature width in degrees, feature exponent.
constexpr float kQc = 0.7f;
constexpr float kPc = 0.4f;
constexpr float kPt = 0.95f;
constexpr float kFeatureWidthDeg = 0.082f;
constexpr float kQf = 0.5f;

// CSF of each opponent channel as a1*sqrt(pi/b1)*exp(-pi^2 x^2/b1) +
// a2*sqrt(pi/b2)*exp(-pi^2 x^2/b2), x in degrees (paper, table 1). The
// achromatic and red-green channels have one term; blue-yellow has two.
struct CsfTerm {
  float a, b;
};
constexpr CsfTerm kCsfY{1.0f, 0.0047f};
constexpr CsfTerm kCsfCx{1.0f, 0.0053f};
constexpr CsfTerm kCsfCz1{34.1f, 0.04f};
constexpr CsfTerm kCsfCz2{13.5f, 0.025f};
constexpr float kLargestB = 0.04f;  // the widest term sets the filter radius

// D65 white in XYZ (Y = 1) and its reciprocal.
constexpr std::array<float, 3> kWhite{0.950428545f, 1.0f, 1.088900371f};
constexpr std::array<float, 3> kInvWhite{1.052156925f, 1.0f, 0.918357670f};

struct Vec3 {
  float x, y, z;
};

float srgb_to_linear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

// sRGB primaries, D65 (exact rational form of the standard matrix).
Vec3 linear_to_xyz(Vec3 c) {
  return {(10135552.0f / 24577794.0f) * c.x + (8788810.0f / 24577794.0f) * c.y + (4435075.0f / 24577794.0f) * c.z,
          (2613072.0f / 12288897.0f) * c.x + (8788810.0f / 12288897.0f) * c.y + (887015.0f / 12288897.0f) * c.z,
          (1425312.0f / 73733382.0f) * c.x + (8788810.0f / 73733382.0f) * c.y + (70074185.0f / 73733382.0f) * c.z};
}

Vec3 xyz_to_linear(Vec3 c) {
  return {3.241003275f * c.x - 1.537398934f * c.y - 0.498615861f * c.z,
          -0.969224334f * c.x + 1.875930071f * c.y + 0.041554224f * c.z,
          0.055639423f * c.x - 0.204011202f * c.y + 1.057148933f * c.z};
}

// YCxCz: CIELab's opponent axes without its cube root (linear in XYZ, so
// that filtering it is filtering light).
Vec3 xyz_to_ycxcz(Vec3 c) {
  const float x = c.x * kInvWhite[0], y = c.y * kInvWhite[1], z = c.z * kInvWhite[2];
  return {116.0f * y - 16.0f, 500.0f * (x - y), 200.0f * (y - z)};
}

Vec3 ycxcz_to_xyz(Vec3 c) {
  const float y = (c.x + 16.0f) / 116.0f;
  const float x = y + c.y / 500.0f;
  const float z = y - c.z / 200.0f;
  return {x * kWhite[0], y * kWhite[1], z * kWhite[2]};
}

Vec3 xyz_to_lab(Vec3 c) {
  constexpr float delta = 6.0f / 29.0f;
  constexpr float delta3 = delta * delta * delta;
  constexpr float slope = 1.0f / (3.0f * delta * delta);
  constexpr float offset = 4.0f / 29.0f;
  auto f = [](float t) { return t > delta3 ? std::pow(t, 1.0f / 3.0f) : slope * t + offset; };
  const float fx = f(c.x * kInvWhite[0]), fy = f(c.y * kInvWhite[1]), fz = f(c.z * kInvWhite[2]);
  return {116.0f * fy - 16.0f, 500.0f * (fx - fy), 200.0f * (fy - fz)};
}

// Hunt effect: chroma is less visible at low lightness.
Vec3 hunt(Vec3 lab) { return {lab.x, 0.01f * lab.x * lab.y, 0.01f * lab.x * lab.z}; }

// HyAB: city-block in lightness, Euclidean in the chroma plane.
float hyab(Vec3 a, Vec3 b) {
  const float da = a.y - b.y, db = a.z - b.z;
  return std::fabs(a.x - b.x) + std::sqrt(da * da + db * db);
}

Vec3 linear_to_hunt_lab(Vec3 c) { return hunt(xyz_to_lab(linear_to_xyz(c))); }

// The largest colour distance, between pure green and pure blue, raised to q_c.
float max_colour_distance() {
  return std::pow(hyab(linear_to_hunt_lab({0, 1, 0}), linear_to_hunt_lab({0, 0, 1})), kQc);
}

// Planar YCxCz of an 8-bit sRGB image.
struct Planes {
  std::vector<float> y, cx, cz;
};

Planes to_ycxcz(const Image8& img) {
  const std::size_t n = static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height);
  Planes p{std::vector<float>(n), std::vector<float>(n), std::vector<float>(n)};
  std::array<float, 256> lut{};
  for (int v = 0; v < 256; ++v) lut[static_cast<std::size_t>(v)] = srgb_to_linear(float(v) / 255.0f);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 c =
        xyz_to_ycxcz(linear_to_xyz({lut[img.rgb[i * 3]], lut[img.rgb[i * 3 + 1]], lut[img.rgb[i * 3 + 2]]}));
    p.y[i] = c.x;
    p.cx[i] = c.y;
    p.cz[i] = c.z;
  }
  return p;
}

float csf_weight(CsfTerm t, float x2) { return t.a * std::sqrt(kPi / t.b) * std::exp(-kPi * kPi * x2 / t.b); }

// One factor of a separable 2-D term: the square root of its amplitude, so
// that the outer product of the two passes carries the whole amplitude.
float csf_sqrt_weight(CsfTerm t, float x2) {
  return std::sqrt(t.a * std::sqrt(kPi / t.b)) * std::exp(-kPi * kPi * x2 / t.b);
}

// 1-D taps of the separable CSF filters, 2r+1 wide. Y and Cx are normalised
// to sum 1; the two blue-yellow terms share one factor so that the 2-D sum
// of both outer products is 1.
struct CsfTaps {
  int radius = 0;
  std::vector<float> y, cx, cz1, cz2;
};

CsfTaps csf_taps(float ppd) {
  CsfTaps t;
  t.radius = static_cast<int>(std::ceil(3.0f * std::sqrt(kLargestB / (2.0f * kPi * kPi)) * ppd));
  const int width = 2 * t.radius + 1;
  t.y.resize(static_cast<std::size_t>(width));
  t.cx.resize(t.y.size());
  t.cz1.resize(t.y.size());
  t.cz2.resize(t.y.size());
  float sy = 0, scx = 0, s1 = 0, s2 = 0;
  for (int i = 0; i < width; ++i) {
    const float x = float(i - t.radius) / ppd;  // degrees
    const float x2 = x * x;
    const auto k = static_cast<std::size_t>(i);
    sy += t.y[k] = csf_weight(kCsfY, x2);
    scx += t.cx[k] = csf_weight(kCsfCx, x2);
    s1 += t.cz1[k] = csf_sqrt_weight(kCsfCz1, x2);
    s2 += t.cz2[k] = csf_sqrt_weight(kCsfCz2, x2);
  }
  const float norm_cz = 1.0f / std::sqrt(s1 * s1 + s2 * s2);
  for (std::size_t k = 0; k < t.y.size(); ++k) {
    t.y[k] *= 1.0f / sy;
    t.cx[k] *= 1.0f / scx;
    t.cz1[k] *= norm_cz;
    t.cz2[k] *= norm_cz;
  }
  return t;
}

// 1-D taps of the feature detectors: a Gaussian (sum 1), its first
// derivative and its second (positive taps sum to 1, negative to -1).
struct FeatureTaps {
  int radius = 0;
  std::vector<float> g, dg, ddg;
};

FeatureTaps feature_taps(float ppd) {
  FeatureTaps t;
  const float sigma = 0.5f * kFeatureWidthDeg * ppd;  // pixels
  t.radius = static_cast<int>(std::ceil(3.0f * sigma));
  const int width = 2 * t.radius + 1;
  t.g.resize(static_cast<std::size_t>(width));
  t.dg.resize(t.g.size());
  t.ddg.resize(t.g.size());
  float sg = 0, dpos = 0, dneg = 0, ddpos = 0, ddneg = 0;
  for (int i = 0; i < width; ++i) {
    const float x = float(i - t.radius);
    const float g = std::exp(-(x * x) / (2.0f * sigma * sigma));
    const float dg = -x * g;
    const float ddg = (x * x / (sigma * sigma) - 1.0f) * g;
    const auto k = static_cast<std::size_t>(i);
    t.g[k] = g;
    t.dg[k] = dg;
    t.ddg[k] = ddg;
    sg += g;
    (dg > 0 ? dpos : dneg) += std::fabs(dg);
    (ddg > 0 ? ddpos : ddneg) += std::fabs(ddg);
  }
  for (std::size_t k = 0; k < t.g.size(); ++k) {
    t.g[k] /= sg;
    t.dg[k] /= t.dg[k] > 0 ? dpos : dneg;
    t.ddg[k] /= t.ddg[k] > 0 ? ddpos : ddneg;
  }
  return t;
}

// Per-pixel colour error in [0, 1] (before the feature exponent).
std::vector<float> colour_error(const Planes& ref, const Planes& test, int w, int h, float ppd) {
  const CsfTaps taps = csf_taps(ppd);
  const int r = taps.radius;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  // Horizontal pass: four planes per image (Y, Cx, Cz term 1, Cz term 2).
  auto horizontal = [&](const Planes& p) {
    std::array<std::vector<float>, 4> out;
    for (auto& v : out) v.resize(n);
    for (int y = 0; y < h; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
      for (int x = 0; x < w; ++x) {
        float a = 0, b = 0, c1 = 0, c2 = 0;
        for (int i = -r; i <= r; ++i) {
          const std::size_t s = row + static_cast<std::size_t>(std::clamp(x + i, 0, w - 1));
          const auto k = static_cast<std::size_t>(i + r);
          a += taps.y[k] * p.y[s];
          b += taps.cx[k] * p.cx[s];
          c1 += taps.cz1[k] * p.cz[s];
          c2 += taps.cz2[k] * p.cz[s];
        }
        out[0][row + static_cast<std::size_t>(x)] = a;
        out[1][row + static_cast<std::size_t>(x)] = b;
        out[2][row + static_cast<std::size_t>(x)] = c1;
        out[3][row + static_cast<std::size_t>(x)] = c2;
      }
    }
    return out;
  };
  const auto hr = horizontal(ref);
  const auto ht = horizontal(test);
  const float cmax = max_colour_distance();
  const float pccmax = kPc * cmax;
  std::vector<float> err(n);
  auto vertical = [&](const std::array<std::vector<float>, 4>& p, int x, int y) {
    float a = 0, b = 0, c1 = 0, c2 = 0;
    for (int i = -r; i <= r; ++i) {
      const std::size_t s =
          static_cast<std::size_t>(std::clamp(y + i, 0, h - 1)) * static_cast<std::size_t>(w) +
          static_cast<std::size_t>(x);
      const auto k = static_cast<std::size_t>(i + r);
      a += taps.y[k] * p[0][s];
      b += taps.cx[k] * p[1][s];
      c1 += taps.cz1[k] * p[2][s];
      c2 += taps.cz2[k] * p[3][s];
    }
    Vec3 lin = xyz_to_linear(ycxcz_to_xyz({a, b, c1 + c2}));
    lin = {std::clamp(lin.x, 0.0f, 1.0f), std::clamp(lin.y, 0.0f, 1.0f), std::clamp(lin.z, 0.0f, 1.0f)};
    return linear_to_hunt_lab(lin);
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float d = std::pow(hyab(vertical(hr, x, y), vertical(ht, x, y)), kQc);
      // Remap: [0, p_c cmax) -> [0, p_t), [p_c cmax, cmax] -> [p_t, 1].
      d = d < pccmax ? d * (kPt / pccmax) : kPt + ((d - pccmax) / (cmax - pccmax)) * (1.0f - kPt);
      err[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] = d;
    }
  }
  return err;
}

// Per-pixel feature difference in [0, 1], already raised to q_f.
std::vector<float> feature_difference(const Planes& ref, const Planes& test, int w, int h, float ppd) {
  const FeatureTaps taps = feature_taps(ppd);
  const int r = taps.radius;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  // Horizontal pass over the achromatic channel normalised to [0, 1]:
  // d/dx, d2/dx2 and the Gaussian (for the y derivatives).
  auto horizontal = [&](const std::vector<float>& lum) {
    std::array<std::vector<float>, 3> out;
    for (auto& v : out) v.resize(n);
    for (int y = 0; y < h; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
      for (int x = 0; x < w; ++x) {
        float dx = 0, ddx = 0, g = 0;
        for (int i = -r; i <= r; ++i) {
          const float v = lum[row + static_cast<std::size_t>(std::clamp(x + i, 0, w - 1))] * (1.0f / 116.0f) +
                          16.0f / 116.0f;
          const auto k = static_cast<std::size_t>(i + r);
          dx += taps.dg[k] * v;
          ddx += taps.ddg[k] * v;
          g += taps.g[k] * v;
        }
        out[0][row + static_cast<std::size_t>(x)] = dx;
        out[1][row + static_cast<std::size_t>(x)] = ddx;
        out[2][row + static_cast<std::size_t>(x)] = g;
      }
    }
    return out;
  };
  const auto hr = horizontal(ref.y);
  const auto ht = horizontal(test.y);
  struct Features {
    float edge, point;
  };
  auto vertical = [&](const std::array<std::vector<float>, 3>& p, int x, int y) {
    float dx = 0, ddx = 0, dy = 0, ddy = 0;
    for (int i = -r; i <= r; ++i) {
      const std::size_t s =
          static_cast<std::size_t>(std::clamp(y + i, 0, h - 1)) * static_cast<std::size_t>(w) +
          static_cast<std::size_t>(x);
      const auto k = static_cast<std::size_t>(i + r);
      dx += taps.g[k] * p[0][s];
      ddx += taps.g[k] * p[1][s];
      dy += taps.dg[k] * p[2][s];
      ddy += taps.ddg[k] * p[2][s];
    }
    return Features{std::sqrt(dx * dx + dy * dy), std::sqrt(ddx * ddx + ddy * ddy)};
  };
  const float inv_sqrt2 = 1.0f / std::sqrt(2.0f);
  std::vector<float> out(n);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Features a = vertical(hr, x, y), b = vertical(ht, x, y);
      const float d = std::max(std::fabs(a.edge - b.edge), std::fabs(a.point - b.point));
      out[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
          std::pow(inv_sqrt2 * d, kQf);
    }
  }
  return out;
}

// Seventeen samples (every 16th entry and the last) of matplotlib's magma
// colour map (van der Walt and Smith, CC0), interpolated linearly between.
constexpr std::array<Vec3, 17> kMagma{{{0.001462f, 0.000466f, 0.013866f},
                                       {0.039608f, 0.031090f, 0.133515f},
                                       {0.113094f, 0.065492f, 0.276784f},
                                       {0.211718f, 0.061992f, 0.418647f},
                                       {0.316654f, 0.071690f, 0.485380f},
                                       {0.414709f, 0.110431f, 0.504662f},
                                       {0.512831f, 0.148179f, 0.507648f},
                                       {0.613617f, 0.181811f, 0.498536f},
                                       {0.716387f, 0.214982f, 0.475290f},
                                       {0.816914f, 0.255895f, 0.436461f},
                                       {0.904281f, 0.319610f, 0.388137f},
                                       {0.960949f, 0.418323f, 0.359630f},
                                       {0.986700f, 0.535582f, 0.382210f},
                                       {0.996096f, 0.653659f, 0.446213f},
                                       {0.996898f, 0.769591f, 0.534892f},
                                       {0.992440f, 0.884330f, 0.640099f},
                                       {0.987053f, 0.991438f, 0.749504f}}};

Vec3 magma(float v) {
  // Sample positions in entries of the 256-entry map: 0, 16, ..., 240, 255.
  const float e = std::clamp(v, 0.0f, 1.0f) * 255.0f;
  const int k = std::min(15, static_cast<int>(e / 16.0f));
  const float lo = float(k * 16), hi = k == 15 ? 255.0f : float(k * 16 + 16);
  const float t = (e - lo) / (hi - lo);
  const Vec3 a = kMagma[static_cast<std::size_t>(k)], b = kMagma[static_cast<std::size_t>(k + 1)];
  return {a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t};
}

}  // namespace

double flip_ppd(double distance_m, double resolution_x, double monitor_width_m) {
  return distance_m * (resolution_x / monitor_width_m) * (3.14159265358979323846 / 180.0);
}

double flip_default_ppd() { return flip_ppd(0.7, 3840.0, 0.7); }

namespace {

// `share` of the total of an ascending error list lies at or below the result.
double weighted_percentile_sorted(const std::vector<float>& sorted, double total, double share) {
  if (total <= 0) return 0.0;
  double running = 0;
  for (float v : sorted) {
    running += v;
    if (running > share * total) return v;
  }
  return sorted.back();
}

double sum_of(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += x;
  return s;
}

}  // namespace

double flip_weighted_percentile(const std::vector<float>& error, double share) {
  std::vector<float> sorted(error);
  std::sort(sorted.begin(), sorted.end());
  return weighted_percentile_sorted(sorted, sum_of(sorted), share);
}

FlipResult flip(const Image8& reference, const Image8& test, double ppd) {
  FlipResult r;
  r.width = reference.width;
  r.height = reference.height;
  const int w = reference.width, h = reference.height;
  if (w <= 0 || h <= 0 || test.width != w || test.height != h || !(ppd > 0)) return r;
  const Planes pr = to_ycxcz(reference), pt = to_ycxcz(test);
  const auto fppd = static_cast<float>(ppd);
  r.error = colour_error(pr, pt, w, h, fppd);
  const std::vector<float> feature = feature_difference(pr, pt, w, h, fppd);
  double sum = 0;
  for (std::size_t i = 0; i < r.error.size(); ++i) {
    // Clamped: a feature difference above 1 would make the exponent negative.
    const float e = std::clamp(std::pow(r.error[i], 1.0f - feature[i]), 0.0f, 1.0f);
    r.error[i] = e;
    sum += e;
    r.max = std::max(r.max, double(e));
  }
  r.mean = sum / double(r.error.size());
  std::vector<float> sorted(r.error);
  std::sort(sorted.begin(), sorted.end());
  r.weighted_median = weighted_percentile_sorted(sorted, sum, 0.5);
  r.weighted_q1 = weighted_percentile_sorted(sorted, sum, 0.25);
  r.weighted_q3 = weighted_percentile_sorted(sorted, sum, 0.75);
  return r;
}

Image8 flip_magma(const FlipResult& result) {
  Image8 img{result.width, result.height, std::vector<std::uint8_t>(result.error.size() * 3)};
  auto byte = [](float c) { return static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f)); };
  for (std::size_t i = 0; i < result.error.size(); ++i) {
    const Vec3 c = magma(result.error[i]);
    img.rgb[i * 3] = byte(c.x);
    img.rgb[i * 3 + 1] = byte(c.y);
    img.rgb[i * 3 + 2] = byte(c.z);
  }
  return img;
}

}  // namespace rt
