// rt-compare: compare two 8-bit images (PNG or PPM) as the grading service does.
// Prints the metrics; with a third argument writes the diff image (PNG).

#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>

#include "core/image_compare.h"
#include "core/image_io.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: rt-compare ACTUAL EXPECTED [DIFF.png] [--threshold N]\n";
    return 1;
  }
  int threshold = 8;
  std::string diff_path;
  for (int i = 3; i < argc; ++i) {
    if (std::string(argv[i]) == "--threshold" && i + 1 < argc) threshold = std::stoi(argv[++i]);
    else diff_path = argv[i];
  }
  rt::Image8 img[2];
  for (int k = 0; k < 2; ++k) {
    std::ifstream in(argv[1 + k], std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    auto d = rt::decode_image(bytes, 1LL << 28);
    if (!d.image) {
      std::cerr << argv[1 + k] << ": " << d.error << "\n";
      return 1;
    }
    img[k] = std::move(*d.image);
  }
  if (img[0].width != img[1].width || img[0].height != img[1].height) {
    std::cerr << "size mismatch: " << img[0].width << "x" << img[0].height << " vs " << img[1].width << "x"
              << img[1].height << "\n";
    return 1;
  }
  const auto r = rt::compare_images(img[0], img[1], threshold);
  std::printf("exact=%.4f%% mad=%.5f max=%d rmse=%.4f psnr=%.2f over%d=%lld (%.4f%%)\n", 100 * r.share_exact(),
              r.mean_abs_diff, r.max_abs_diff, r.rmse, r.psnr_db, threshold, (long long)r.pixels_over,
              100 * r.share_over());
  if (!diff_path.empty()) {
    std::ofstream out(diff_path, std::ios::binary);
    const std::string png = rt::encode_png(rt::diff_image(img[0], img[1], threshold));
    out.write(png.data(), static_cast<std::streamsize>(png.size()));
  }
  return 0;
}
