// Image encodings and the reference-image decoder, and the comparison the
// golden tests rely on.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>

#include <utility>

#include <gtest/gtest.h>

#include "core/metrics/image_compare.h"
#include "core/image/image_io.h"
#include "core/image/image_thumbnail.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

constexpr std::int64_t kMaxPixels = std::int64_t{1} << 24;

Image8 noise_image(int w, int h, std::uint32_t seed) {
  std::mt19937 gen(seed);
  Image8 img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * h * 3)};
  for (auto& v : img.rgb) v = static_cast<std::uint8_t>(gen() & 0xff);
  return img;
}

// Smooth where Up wins, noisy where Sub does not help: both PNG filters get used.
Image8 mixed_image(int w, int h) {
  Image8 img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * h * 3)};
  std::mt19937 gen(99u);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = &img.rgb[(static_cast<std::size_t>(y) * w + x) * 3];
      if ((y / 16) % 2 == 0) {
        p[0] = static_cast<std::uint8_t>(x);
        p[1] = static_cast<std::uint8_t>(y);
        p[2] = static_cast<std::uint8_t>(x ^ y);
      } else {
        p[0] = p[1] = p[2] = static_cast<std::uint8_t>(gen() & 0xff);
      }
    }
  }
  return img;
}

void expect_same_pixels(const Image8& actual, const Image8& expected) {
  ASSERT_EQ(actual.width, expected.width);
  ASSERT_EQ(actual.height, expected.height);
  ASSERT_EQ(actual.rgb.size(), expected.rgb.size());
  EXPECT_TRUE(actual.rgb == expected.rgb) << "pixels differ";
}

TEST(Png, encode_then_decode_gives_the_same_pixels) {
  for (const auto& [w, h] : {std::pair{1, 1}, std::pair{3, 2}, std::pair{2, 3}, std::pair{17, 5},
                             std::pair{640, 480}}) {
    const Image8 img = w * h > 100 ? mixed_image(w, h) : noise_image(w, h, static_cast<std::uint32_t>(w * 31 + h));
    const std::string png = encode_png(img);
    ASSERT_EQ(png.compare(0, 8, "\x89PNG\r\n\x1a\n", 8), 0);
    const DecodeResult d = decode_image(png, kMaxPixels);
    ASSERT_TRUE(d.image) << w << "x" << h << ": " << d.error;
    expect_same_pixels(*d.image, img);
  }
}

TEST(Png, full_hd_decodes_exactly) {
  const Image8 img = mixed_image(1920, 1080);
  const DecodeResult d = decode_image(encode_png(img), kMaxPixels);
  ASSERT_TRUE(d.image) << d.error;
  expect_same_pixels(*d.image, img);
}

TEST(Png, reference_images_reencode_losslessly) {
  // practice1.png is a 4-bit palette PNG, practice2.png 8-bit RGB: other
  // encoders than ours, decoded, re-encoded by ours, decoded again.
  for (const char* name : {"practice1.png", "practice2.png"}) {
    const auto bytes = read_file(course_dir() / name);
    ASSERT_TRUE(bytes) << name;
    const DecodeResult ref = decode_image(*bytes, kMaxPixels);
    ASSERT_TRUE(ref.image) << name << ": " << ref.error;
    const DecodeResult again = decode_image(encode_png(*ref.image), kMaxPixels);
    ASSERT_TRUE(again.image) << name << ": " << again.error;
    expect_same_pixels(*again.image, *ref.image);
  }
}

TEST(Ppm, encode_then_decode_gives_the_same_pixels) {
  const Image8 img = noise_image(13, 7, 5u);
  const std::string ppm = encode_ppm(img);
  const std::string header = "P6\n13 7\n255\n";
  EXPECT_EQ(ppm.substr(0, header.size()), header);
  EXPECT_EQ(ppm.size(), header.size() + 13u * 7u * 3u);
  const DecodeResult d = decode_image(ppm, kMaxPixels);
  ASSERT_TRUE(d.image) << d.error;
  expect_same_pixels(*d.image, img);
}

// A PNG signature and IHDR claiming w x h, and nothing else. The CRC is
// computed so the header is well formed; only the claim is outrageous.
std::string png_header_only(std::uint32_t w, std::uint32_t h) {
  auto be32 = [](std::string& s, std::uint32_t v) {
    for (int i = 3; i >= 0; --i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  };
  std::string chunk = "IHDR";
  be32(chunk, w);
  be32(chunk, h);
  chunk += std::string("\x08\x02\x00\x00\x00", 5);
  std::uint32_t crc = 0xffffffffu;
  for (const char c : chunk) {
    crc ^= static_cast<std::uint8_t>(c);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  std::string png("\x89PNG\r\n\x1a\n", 8);
  be32(png, 13);
  png += chunk;
  be32(png, crc ^ 0xffffffffu);
  return png;
}

TEST(DecodeImage, refuses_more_pixels_than_allowed) {
  // A real image just over the limit.
  const std::string png = encode_png(noise_image(100, 100, 1u));
  DecodeResult d = decode_image(png, 100 * 100 - 1);
  EXPECT_FALSE(d.image);
  EXPECT_NE(d.error.find("exceeds the limit"), std::string::npos) << d.error;
  EXPECT_TRUE(decode_image(png, 100 * 100).image);  // at the limit is fine

  // Headers that claim 5000 x 5000 (25 M pixels, over the 16.7 M allowed)
  // with no pixel data: refused from the header alone, before anything is
  // allocated for the pixels.
  d = decode_image(png_header_only(5000, 5000), kMaxPixels);
  EXPECT_FALSE(d.image);
  EXPECT_NE(d.error.find("5000x5000 exceeds the limit"), std::string::npos) << d.error;
  d = decode_image("P6\n5000 5000\n255\n", kMaxPixels);
  EXPECT_FALSE(d.image);
  EXPECT_NE(d.error.find("exceeds the limit"), std::string::npos) << d.error;
  // 100000 x 100000 stb_image itself refuses as too large; refused either way.
  EXPECT_FALSE(decode_image(png_header_only(100000, 100000), kMaxPixels).image);
  EXPECT_FALSE(decode_image("P6\n100000 100000\n255\n", kMaxPixels).image);
}

TEST(DecodeImage, refuses_garbage_and_truncated_images) {
  EXPECT_FALSE(decode_image("", kMaxPixels).image);
  const DecodeResult junk = decode_image("GIF89a...", kMaxPixels);
  EXPECT_FALSE(junk.image);
  EXPECT_NE(junk.error.find("not a PNG"), std::string::npos) << junk.error;
  const std::string png = encode_png(noise_image(64, 64, 2u));
  for (const std::size_t keep : {std::size_t{8}, std::size_t{20}, std::size_t{40}, png.size() / 2}) {
    const DecodeResult d = decode_image(std::string_view(png).substr(0, keep), kMaxPixels);
    EXPECT_FALSE(d.image) << "truncated to " << keep << " bytes";
    EXPECT_FALSE(d.error.empty());
  }
}

// stb_image 2.27 accepts a P6 body shorter than its header promises and fills
// the rest from uninitialised memory: decode_image reads P6 itself.
TEST(DecodeImage, refuses_truncated_ppm) {
  const DecodeResult d = decode_image("P6\n4 4\n255\nabc", kMaxPixels);  // 3 of 48 pixel bytes
  EXPECT_FALSE(d.image);
}

HdrImage small_hdr() {
  HdrImage img{3, 2, {}};
  for (int i = 0; i < 18; ++i) img.rgb.push_back(static_cast<float>(i) * 0.5f - 1.0f);
  return img;
}

TEST(Pfm, header_and_bottom_to_top_rows) {
  const HdrImage img = small_hdr();
  const std::string pfm = encode_pfm(img);
  const std::string header = "PF\n3 2\n-1.0\n";
  ASSERT_EQ(pfm.substr(0, header.size()), header);
  ASSERT_EQ(pfm.size(), header.size() + 18 * sizeof(float));
  float first_row[9];
  std::memcpy(first_row, pfm.data() + header.size(), sizeof first_row);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(first_row[i], img.rgb[9 + static_cast<std::size_t>(i)]) << i;
}

TEST(F32, raw_top_to_bottom_floats) {
  const HdrImage img = small_hdr();
  const std::string f32 = encode_f32(img);
  ASSERT_EQ(f32.size(), 18 * sizeof(float));
  EXPECT_EQ(std::memcmp(f32.data(), img.rgb.data(), f32.size()), 0);
}

TEST(ImageFormat, names_round_trip) {
  for (const auto f : {ImageFormat::png, ImageFormat::ppm, ImageFormat::pfm, ImageFormat::f32}) {
    EXPECT_EQ(image_format_from_name(image_format_name(f)), f);
    EXPECT_FALSE(image_format_mime(f).empty());
  }
  EXPECT_FALSE(image_format_from_name("bmp"));
  EXPECT_FALSE(image_format_from_name("PNG"));
}

TEST(CompareImages, counts_exact_and_over_threshold_pixels) {
  const Image8 a = noise_image(10, 10, 3u);
  CompareResult r = compare_images(a, a);
  EXPECT_EQ(r.pixels, 100);
  EXPECT_EQ(r.pixels_exact, 100);
  EXPECT_EQ(r.pixels_over, 0);
  EXPECT_EQ(r.max_abs_diff, 0);
  EXPECT_EQ(r.mean_abs_diff, 0.0);
  EXPECT_TRUE(std::isinf(r.psnr_db));

  Image8 b = a;
  b.rgb[0] = static_cast<std::uint8_t>(a.rgb[0] < 128 ? a.rgb[0] + 9 : a.rgb[0] - 9);  // pixel 0: off by 9
  b.rgb[4] = static_cast<std::uint8_t>(a.rgb[4] < 128 ? a.rgb[4] + 8 : a.rgb[4] - 8);  // pixel 1: off by 8
  r = compare_images(b, a);
  EXPECT_EQ(r.pixels_exact, 98);
  EXPECT_EQ(r.pixels_over, 1);  // 8 is within the threshold, 9 is over
  EXPECT_EQ(r.max_abs_diff, 9);
  EXPECT_DOUBLE_EQ(r.mean_abs_diff, 17.0 / 300.0);
  EXPECT_DOUBLE_EQ(r.share_over(), 0.01);
  EXPECT_EQ(compare_images(b, a, 7).pixels_over, 2);

  const Image8 d = diff_image(b, a);
  EXPECT_GT(d.rgb[0], 128);  // over: red
  EXPECT_EQ(d.rgb[5], 96);   // within: dark blue
  EXPECT_EQ(d.rgb[6] + d.rgb[7] + d.rgb[8], 0);  // equal: black (no marks below 480 pixels)
}

// At 1080p a lone differing pixel is a 9x9 square (radius 4), not one pixel
// lost in 2 million: the black diff.png with isolated pixels.
TEST(ImageCompare, diff_marks_isolated_pixels_visibly_at_1080p) {
  Image8 a;
  a.width = 1920;
  a.height = 1080;
  a.rgb.assign(static_cast<std::size_t>(a.width) * a.height * 3, 50);
  Image8 b = a;
  auto at = [&](const Image8& im, int x, int y, int c) { return im.rgb[(static_cast<std::size_t>(y) * im.width + x) * 3 + c]; };
  b.rgb[(static_cast<std::size_t>(500) * a.width + 1000) * 3] = 90;  // (1000, 500): over the threshold
  b.rgb[(static_cast<std::size_t>(20) * a.width + 20) * 3 + 1] = 53;  // (20, 20): within it
  ASSERT_EQ(diff_mark_radius(a.width, a.height), 4);
  const Image8 d = diff_image(b, a);
  EXPECT_EQ(at(d, 1000, 500, 0), 128 + 40);  // the pixel keeps its own colour
  for (const auto& [x, y] : {std::pair{996, 496}, {1004, 504}, {1000, 496}, {996, 504}}) {
    EXPECT_EQ(at(d, x, y, 0), 200) << x << "," << y;  // its square's corners and edges
  }
  for (const auto& [x, y] : {std::pair{995, 500}, {1005, 500}, {1000, 495}, {1000, 505}}) {
    EXPECT_EQ(at(d, x, y, 0) + at(d, x, y, 2), 0) << x << "," << y;  // outside: black
  }
  EXPECT_EQ(at(d, 24, 24, 2), 96);
  EXPECT_EQ(at(d, 24, 24, 0), 0);
  EXPECT_EQ(at(d, 25, 20, 2), 0);
  std::size_t marked = 0;
  for (std::size_t i = 0; i < d.rgb.size(); i += 3) marked += (d.rgb[i] | d.rgb[i + 2]) != 0 ? 1 : 0;
  EXPECT_EQ(marked, 2u * 81u);
}

// The gallery's thumbnails: longest side 256, aspect kept, pixels the mean of
// what they cover (a 2x2 checker of 0 and 255 averages to 128).
TEST(ImageThumbnail, longest_side_within_the_limit_and_means_of_blocks) {
  Image8 big;
  big.width = 1024;
  big.height = 512;
  big.rgb.resize(static_cast<std::size_t>(big.width) * big.height * 3);
  for (int y = 0; y < big.height; ++y) {
    for (int x = 0; x < big.width; ++x) {
      std::uint8_t* p = &big.rgb[(static_cast<std::size_t>(y) * big.width + x) * 3];
      p[0] = ((x + y) % 2) != 0 ? 255 : 0;  // checker: 4x4 blocks average to 127.5
      p[1] = x < big.width / 2 ? 10 : 200;  // left half / right half
      p[2] = 77;
    }
  }
  const Image8 t = thumbnail(big, 256);
  ASSERT_EQ(t.width, 256);
  ASSERT_EQ(t.height, 128);
  ASSERT_EQ(t.rgb.size(), 256u * 128u * 3u);
  for (int x : {0, 127, 128, 255}) {
    const std::uint8_t* p = &t.rgb[(static_cast<std::size_t>(64) * t.width + x) * 3];
    EXPECT_EQ(p[0], 128) << x;
    EXPECT_EQ(p[1], x < 128 ? 10 : 200) << x;
    EXPECT_EQ(p[2], 77) << x;
  }
  Image8 tall = big;
  tall.width = 3;
  tall.height = 1000;
  tall.rgb.assign(3u * 1000u * 3u, 9);
  const Image8 tt = thumbnail(tall, 256);
  EXPECT_EQ(tt.height, 256);
  EXPECT_EQ(tt.width, 1);  // 3 * 0.256 rounds to 1: never 0
  EXPECT_EQ(tt.rgb[0], 9);
  Image8 small;
  small.width = 200;
  small.height = 100;
  small.rgb.assign(200u * 100u * 3u, 3);
  EXPECT_EQ(thumbnail(small, 256).width, 200);  // within the limit: unchanged
}

}  // namespace
}  // namespace rt::test
