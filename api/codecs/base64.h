#pragma once
// Base64 (RFC 4648, standard alphabet) for images carried inside JSON.

#include <optional>
#include <string>
#include <string_view>

namespace rt::api {

// Decodes; whitespace is skipped, padding optional; nullopt on any other
// byte outside the alphabet or a dangling 6-bit group. A "data:...;base64,"
// prefix is accepted and dropped.
[[nodiscard]] std::optional<std::string> base64_decode(std::string_view in);
[[nodiscard]] std::string base64_encode(std::string_view in);

}  // namespace rt::api
