#include "api/codecs/nearest_name.h"

#include <algorithm>
#include <array>
#include <cstddef>

namespace rt::api {

namespace {

constexpr std::size_t kMaxWord = 64;

char fold(char c) { return c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c; }

// Optimal string alignment distance (Damerau-Levenshtein without repeated
// edits of one substring), both lengths <= kMaxWord: three rows on the stack.
std::size_t distance(std::string_view a, std::string_view b) {
  std::array<std::size_t, kMaxWord + 1> prev2{}, prev{}, cur{};
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cost = fold(a[i - 1]) == fold(b[j - 1]) ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && fold(a[i - 1]) == fold(b[j - 2]) && fold(a[i - 2]) == fold(b[j - 1])) {
        cur[j] = std::min(cur[j], prev2[j - 2] + 1);
      }
    }
    prev2 = prev;
    prev = cur;
  }
  return prev[b.size()];
}

}  // namespace

std::optional<std::string_view> nearest_name(std::string_view word, std::span<const std::string_view> names) {
  if (word.empty() || word.size() > kMaxWord) return std::nullopt;
  std::optional<std::string_view> best;
  std::size_t best_d = 0;
  for (const std::string_view n : names) {
    if (n.size() > kMaxWord) continue;
    const std::size_t allowed = n.size() <= 4 ? 1 : 2;
    const std::size_t longer = std::max(n.size(), word.size());
    const std::size_t shorter = std::min(n.size(), word.size());
    if (longer - shorter > allowed) continue;  // cannot be close enough: skip the table
    const std::size_t d = distance(word, n);
    if (d <= allowed && (!best || d < best_d)) {
      best = n;
      best_d = d;
    }
  }
  return best;
}

}  // namespace rt::api
