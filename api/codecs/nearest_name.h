#pragma once
// "Did you mean ...?": the known name closest to a mistyped one.

#include <optional>
#include <span>
#include <string_view>

namespace rt::api {

// The name of `names` closest to `word` by edit distance (insertions,
// deletions, substitutions and swaps of neighbours, letters compared without
// case), if it is close enough to be a typo: at most 1 edit for names of up
// to 4 characters, 2 for longer ones. Words longer than 64 characters match
// nothing (the cost stays bounded whatever the input). Ties go to the first
// name in `names`.
[[nodiscard]] std::optional<std::string_view> nearest_name(std::string_view word,
                                                           std::span<const std::string_view> names);

}  // namespace rt::api
