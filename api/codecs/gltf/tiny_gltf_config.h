#pragma once
// tinygltf (Debian's libtinygltf-dev 2.7, header-only) as every file of ours
// includes it: the same configuration everywhere, and exactly one .cpp
// (api/codecs/gltf/gltf_load.cpp) defines TINYGLTF_IMPLEMENTATION.
//
// - No stb: textures are skipped (SCENE.md §6), so images are never decoded
//   (api/codecs/gltf/gltf_load.cpp also drops the "images" array before tinygltf sees it).
// - No file system of its own: TINYGLTF_NO_FS leaves its callbacks null, and
//   api/codecs/gltf/gltf_load.cpp installs ones that open nothing unless the caller named
//   a resource directory (the CLI), and then only files inside it. Its
//   default ExpandFilePath would also run wordexp(3) on a URI.
// - TINYGLTF_NO_EXTERNAL_IMAGE: an image URI is never looked up either.
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_FS
#include <tiny_gltf.h>
