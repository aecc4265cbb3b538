// The one translation unit that compiles tinygltf (api/codecs/gltf/tiny_gltf_config.h).
// Its writer (compiled, never called) needs <fstream> even under TINYGLTF_NO_FS.
#include <fstream>
#define TINYGLTF_IMPLEMENTATION
#include "api/codecs/gltf/gltf_load.h"
#include "api/codecs/gltf/gltf_schema.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <exception>
#include <limits>
#include <utility>

#include <nlohmann/json.hpp>

namespace rt::api {
namespace {

using nlohmann::json;

constexpr std::uint32_t kChunkJson = 0x4E4F534A;  // "JSON", little-endian
constexpr std::uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

SceneIssue issue(std::string pointer, std::string message) {
  SceneIssue i;
  i.pointer = std::move(pointer);
  i.message = std::move(message);
  return i;
}

std::uint32_t le32(std::string_view b, std::size_t at) {
  const auto u = [&](std::size_t k) { return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + k])); };
  return u(0) | (u(1) << 8) | (u(2) << 16) | (u(3) << 24);
}

void put_le32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}

struct Glb {
  std::string_view json;
  std::optional<std::string_view> bin;
};

// The GLB container (glTF 2.0 §4.4): a 12-byte header (magic, version 2,
// total length), then chunks of (length, type, data); the first is JSON, an
// optional second is BIN, any others are ignored. Every length is checked
// against the bytes that actually arrived.
bool split_glb(std::string_view b, Glb& out, std::vector<SceneIssue>& errors) {
  const auto fail = [&](std::string m) {
    errors.push_back(issue("", "GLB: " + std::move(m)));
    return false;
  };
  if (b.size() < 12) return fail("the 12-byte header is truncated (the body has " + std::to_string(b.size()) + " bytes)");
  if (const std::uint32_t v = le32(b, 4); v != 2) return fail("version " + std::to_string(v) + "; only glTF 2 is read");
  const std::uint32_t length = le32(b, 8);
  if (length > b.size()) {
    return fail("the header says " + std::to_string(length) + " bytes but only " + std::to_string(b.size()) +
                " arrived (truncated)");
  }
  if (length < b.size()) {
    return fail("the header says " + std::to_string(length) + " bytes but the body has " + std::to_string(b.size()));
  }
  std::size_t pos = 12;
  int k = 0;
  for (; pos < b.size(); ++k) {
    if (b.size() - pos < 8) return fail("chunk " + std::to_string(k) + "'s 8-byte header is truncated at byte " + std::to_string(pos));
    const std::uint32_t clen = le32(b, pos), ctype = le32(b, pos + 4);
    if (clen > b.size() - pos - 8) {
      return fail("chunk " + std::to_string(k) + " claims " + std::to_string(clen) + " bytes but only " +
                  std::to_string(b.size() - pos - 8) + " remain (truncated)");
    }
    const std::string_view data = b.substr(pos + 8, clen);
    if (k == 0) {
      if (ctype != kChunkJson) return fail("the first chunk must be JSON");
      out.json = data;
    } else if (k == 1 && ctype == kChunkBin) {
      out.bin = data;
    }
    pos += 8 + std::size_t{clen};
  }
  if (k == 0) return fail("there is no JSON chunk");
  return true;
}

// The data: URIs tinygltf decodes for a buffer (anything else it would take
// for a file name).
bool is_buffer_data_uri(std::string_view uri) {
  return uri.rfind("data:application/octet-stream;base64,", 0) == 0 ||
         uri.rfind("data:application/gltf-buffer;base64,", 0) == 0;
}

// A URI's path with its %XX escapes decoded (as tinygltf decodes it), or
// nullopt when an escape is malformed.
std::optional<std::string> percent_decode(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '%') {
      out.push_back(s[i]);
      continue;
    }
    if (i + 2 >= s.size() || std::isxdigit(static_cast<unsigned char>(s[i + 1])) == 0 ||
        std::isxdigit(static_cast<unsigned char>(s[i + 2])) == 0) {
      return std::nullopt;
    }
    out.push_back(static_cast<char>(std::stoi(std::string(s.substr(i + 1, 2)), nullptr, 16)));
    i += 2;
  }
  return out;
}

// A relative path that stays inside its directory: no scheme, not absolute,
// no ".." segment, no backslash, no NUL.
bool stays_inside(std::string_view path) {
  if (path.empty() || path.front() == '/' || path.find('\\') != std::string_view::npos ||
      path.find('\0') != std::string_view::npos) {
    return false;
  }
  const std::size_t colon = path.find(':'), slash = path.find('/');
  if (colon != std::string_view::npos && (slash == std::string_view::npos || colon < slash)) return false;  // a scheme
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    if (path.substr(start, end - start) == "..") return false;
    start = end + 1;
  }
  return true;
}

// Checks the document before tinygltf reads it: the buffer URIs (the only
// thing tinygltf would fetch), the extensions it requires, and drops the
// images (textures are skipped; tinygltf would otherwise index the buffers
// with an image's unchecked bufferView offset).
bool prepare_document(json& doc, bool glb, bool has_bin, const GltfLoadOptions& options,
                      std::vector<std::pair<std::size_t, std::string>>& files, std::vector<SceneIssue>& errors,
                      std::vector<SceneIssue>& warnings) {
  if (!doc.is_object()) {
    errors.push_back(issue("", "a glTF is a JSON object"));
    return false;
  }
  check_gltf_types(doc, errors);
  if (!errors.empty()) return false;
  if (const auto it = doc.find("buffers"); it != doc.end() && it->is_array()) {
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& buf = (*it)[i];
      const std::string at = "/buffers/" + std::to_string(i);
      if (!buf.is_object()) continue;  // tinygltf names the type error
      const auto u = buf.find("uri");
      if (u == buf.end()) {
        if (!glb) errors.push_back(issue(at + "/uri", "a .gltf buffer needs a uri (a GLB's may use its BIN chunk)"));
        else if (!has_bin) errors.push_back(issue(at, "the buffer has no uri and the GLB has no BIN chunk"));
        continue;
      }
      if (!u->is_string()) {
        errors.push_back(issue(at + "/uri", "must be a string"));
        continue;
      }
      const std::string& uri = u->get_ref<const std::string&>();
      const std::string shown = "'" + uri.substr(0, 120) + (uri.size() > 120 ? "...'" : "'");
      if (uri.rfind("data:", 0) == 0) {
        if (!is_buffer_data_uri(uri)) {
          errors.push_back(issue(at + "/uri", "a data: URI must be data:application/octet-stream;base64,... or "
                                              "data:application/gltf-buffer;base64,..."));
        }
        continue;
      }
      if (!options.resource_dir) {
        errors.push_back(issue(at + "/uri", shown + " names a file: an uploaded glTF may only use data: URIs and a "
                                            "GLB's own BIN chunk (SCENE.md §6)"));
        continue;
      }
      const auto path = percent_decode(uri);
      if (!path || !stays_inside(*path)) {
        errors.push_back(issue(at + "/uri", shown + " is not a relative path inside the scene file's directory"));
      } else {
        files.emplace_back(i, *path);
      }
    }
  }
  if (const auto it = doc.find("extensionsRequired"); it != doc.end() && it->is_array()) {
    static constexpr std::string_view kRead[] = {"KHR_lights_punctual", "KHR_materials_ior",
                                                 "KHR_materials_emissive_strength", "KHR_texture_transform"};
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& e = (*it)[i];
      if (!e.is_string()) continue;
      const std::string& name = e.get_ref<const std::string&>();
      // Those that only change how a material looks fall back to its factors.
      const bool looks = name.rfind("KHR_materials_", 0) == 0 || name.rfind("KHR_texture_", 0) == 0 ||
                         name == "KHR_technique_webgl";
      if (looks && std::find(std::begin(kRead), std::end(kRead), name) == std::end(kRead)) {
        warnings.push_back(issue("/extensionsRequired/" + std::to_string(i),
                                 name.substr(0, 80) + " is skipped (materials use their glTF 2.0 factors)"));
      } else if (std::find(std::begin(kRead), std::end(kRead), name) == std::end(kRead)) {
        errors.push_back(issue("/extensionsRequired/" + std::to_string(i),
                               "the glTF requires " + name.substr(0, 80) + ", which this renderer does not read"));
      }
    }
  }
  if (const auto it = doc.find("images"); it != doc.end()) {
    if (it->is_array() && !it->empty()) {
      warnings.push_back(issue("/images", std::to_string(it->size()) + " image(s): textures are skipped"));
    }
    doc.erase(it);
  }
  return errors.empty();
}

// tinygltf's file system (TINYGLTF_NO_FS leaves it none): nothing outside
// the resource directory, nothing at all without one. Paths arrive already
// joined as dir + "/" + the URI's decoded path.
struct FsContext {
  const GltfLoadOptions* options = nullptr;
  std::string dir;  // resource_dir without a trailing '/'
};

bool inside(const FsContext& c, const std::string& path) {
  if (!c.options->resource_dir) return false;
  const std::string prefix = c.dir.back() == '/' ? c.dir : c.dir + "/";  // dir "/" stays "/"
  return path.size() > prefix.size() && path.compare(0, prefix.size(), prefix) == 0 &&
         stays_inside(std::string_view(path).substr(prefix.size()));
}

bool fs_file_exists(const std::string& path, void* user) {
  const auto& c = *static_cast<FsContext*>(user);
  if (c.options->log != nullptr) ++c.options->log->lookups;
  if (!inside(c, path)) {
    if (c.options->log != nullptr) c.options->log->refused.push_back(path);
    return false;
  }
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string fs_expand(const std::string& path, void*) { return path; }  // never wordexp

bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  const auto& c = *static_cast<FsContext*>(user);
  if (!inside(c, path)) {
    if (c.options->log != nullptr) c.options->log->refused.push_back(path);
    if (err != nullptr) *err = "outside the scene file's directory";
    return false;
  }
  if (c.options->log != nullptr) ++c.options->log->opens;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (err != nullptr) *err = std::strerror(errno);
    return false;
  }
  struct stat st {};
  bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
  if (ok && static_cast<std::uint64_t>(st.st_size) > c.options->max_file_bytes) {
    if (err != nullptr) *err = "larger than the " + std::to_string(c.options->max_file_bytes) + "-byte limit";
    ::close(fd);
    return false;
  }
  if (ok) {
    out->resize(static_cast<std::size_t>(st.st_size));
    std::size_t done = 0;
    while (ok && done < out->size()) {
      const ssize_t n = ::read(fd, out->data() + done, out->size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) ok = false;
      else done += static_cast<std::size_t>(n);
    }
  }
  if (!ok && err != nullptr) *err = "cannot read it";
  ::close(fd);
  return ok;
}

bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err != nullptr) *err = "the renderer writes no files";
  return false;
}

// Textures are skipped: an image is never decoded.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
  return true;
}

void add_lines(const std::string& text, std::vector<SceneIssue>& to) {
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    if (end > start) to.push_back(issue("", "glTF: " + text.substr(start, std::min<std::size_t>(end - start, 300))));
    start = end + 1;
  }
}

}  // namespace

bool is_glb(std::string_view bytes) { return bytes.size() >= 4 && bytes.substr(0, 4) == "glTF"; }

bool load_gltf_model(std::string_view bytes, const GltfLoadOptions& options, tinygltf::Model& model,
                     std::vector<SceneIssue>& errors, std::vector<SceneIssue>& warnings) {
  try {
    const bool glb = is_glb(bytes);
    Glb parts;
    if (glb) {
      if (!split_glb(bytes, parts, errors)) return false;
    } else {
      parts.json = bytes;
    }
    json doc;
    try {
      doc = json::parse(parts.json.begin(), parts.json.end());
    } catch (const json::parse_error& e) {
      errors.push_back(issue("", std::string("glTF JSON: ") + e.what()));
      return false;
    }
    std::vector<std::pair<std::size_t, std::string>> files;  // (buffer, path) of the URIs that name files
    if (!prepare_document(doc, glb, parts.bin.has_value(), options, files, errors, warnings)) return false;

    // tinygltf reads the checked document: as a GLB again (its BIN chunk
    // padded to 4 bytes, which tinygltf insists on) or as JSON.
    std::string text = doc.dump(-1, ' ', false, json::error_handler_t::replace);
    std::string input;
    if (glb) {
      while (text.size() % 4 != 0) text.push_back(' ');
      std::string bin(parts.bin.value_or(std::string_view{}));
      while (bin.size() % 4 != 0) bin.push_back('\0');
      const std::uint64_t total = 12 + 8 + text.size() + (parts.bin ? 8 + bin.size() : 0);
      if (total > std::numeric_limits<std::uint32_t>::max()) {
        errors.push_back(issue("", "GLB: larger than 4 GB"));
        return false;
      }
      input.reserve(static_cast<std::size_t>(total));
      input.append("glTF");
      put_le32(input, 2);
      put_le32(input, static_cast<std::uint32_t>(total));
      put_le32(input, static_cast<std::uint32_t>(text.size()));
      put_le32(input, kChunkJson);
      input.append(text);
      if (parts.bin) {
        put_le32(input, static_cast<std::uint32_t>(bin.size()));
        put_le32(input, kChunkBin);
        input.append(bin);
      }
    } else {
      input = std::move(text);
      if (input.size() > std::numeric_limits<std::uint32_t>::max()) {
        errors.push_back(issue("", "glTF: larger than 4 GB"));
        return false;
      }
    }

    FsContext ctx;
    ctx.options = &options;
    if (options.resource_dir) {
      ctx.dir = options.resource_dir->empty() ? "." : *options.resource_dir;
      while (ctx.dir.size() > 1 && ctx.dir.back() == '/') ctx.dir.pop_back();
    }
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&skip_image, nullptr);
    loader.SetFsCallbacks(tinygltf::FsCallbacks{&fs_file_exists, &fs_expand, &fs_read, &fs_write, &ctx});
    std::string err, warn;
    const auto size = static_cast<unsigned int>(input.size());
    const bool ok =
        glb ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(input.data()),
                                          size, ctx.dir)
            : loader.LoadASCIIFromString(&model, &err, &warn, input.data(), size, ctx.dir);
    add_lines(warn, warnings);
    if (!ok) {
      // A .bin that is missing or unreadable: name its buffer.
      for (const auto& [i, path] : files) {
        if (err.find(" : " + path) != std::string::npos || err.find("/" + path + " ") != std::string::npos) {
          errors.push_back(issue("/buffers/" + std::to_string(i) + "/uri",
                                 "'" + path.substr(0, 120) + "' is missing or unreadable beside the scene file"));
          return false;
        }
      }
      add_lines(err, errors);
      if (errors.empty()) errors.push_back(issue("", "glTF: tinygltf could not read it"));
      return false;
    }
    return true;
  } catch (const std::exception& e) {
    errors.push_back(issue("", std::string("glTF: ") + e.what()));
    return false;
  }
}

}  // namespace rt::api
