#!/usr/bin/env bash
# ./run.sh               set up, build, and start the render server on 127.0.0.1:8080
# ./run.sh SCENE OUT     render one scene to an image (the course grading bot's call)
# ./run.sh SCENE.gltf WIDTH HEIGHT SAMPLES OUT
#                        render a glTF (.gltf or .glb) scene at that size and samples
#                        per pixel (homework 6's call); its .bin files beside it
set -euo pipefail
cd "$(dirname "$0")"
source scripts/deps.sh
ensure_packages
if [ $# -eq 5 ] && [[ "$2" =~ ^[0-9]+$ ]] && [[ "$3" =~ ^[0-9]+$ ]] && [[ "$4" =~ ^[0-9]+$ ]]; then
  build_project rt-render
  exec build/bin/rt-render "$1" "$5" --size "$2x$3" --samples "$4"
fi
if [ $# -ge 2 ]; then
  build_project rt-render
  exec build/bin/rt-render "$@"
fi
build_project rt-server
exec build/bin/rt-server --host 127.0.0.1 --port 8080 "$@"
