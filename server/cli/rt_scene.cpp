// rt-scene: course scenes from the command line.
//   rt-scene --random --homework 1|2|3|5 --seed S [-o FILE]
// prints (or writes) a random scene in the course bot's style
// (api/grading/random_scene.h); the same seed gives the same bytes.

#include <charconv>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <string_view>

#include "api/grading/random_scene.h"

namespace {

int usage() {
  std::cerr << "usage: rt-scene --random --homework 1|2|3|5 --seed S [-o FILE]\n";
  return 1;
}

template <class T>
bool parse(std::string_view s, T& out) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size();
}

}  // namespace

int main(int argc, char** argv) {
  bool random = false;
  int homework = 0;
  std::uint64_t seed = 0;
  bool have_seed = false;
  std::string out_path;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--random") {
      random = true;
    } else if (a == "--homework" && has_value) {
      if (!parse(argv[++i], homework)) return usage();
    } else if (a == "--seed" && has_value) {
      if (!parse(argv[++i], seed)) return usage();
      have_seed = true;
    } else if ((a == "-o" || a == "--output") && has_value) {
      out_path = argv[++i];
    } else {
      return usage();
    }
  }
  if (!random || !have_seed) return usage();
  const auto text = rt::api::random_scene(homework, seed);
  if (!text) {
    std::cerr << "rt-scene: homework must be 1, 2, 3 or 5\n";
    return 1;
  }
  if (out_path.empty()) {
    std::fwrite(text->data(), 1, text->size(), stdout);
    return 0;
  }
  std::ofstream out(out_path, std::ios::binary);
  out.write(text->data(), static_cast<std::streamsize>(text->size()));
  if (!out) {
    std::cerr << "rt-scene: cannot write " << out_path << "\n";
    return 1;
  }
  return 0;
}
