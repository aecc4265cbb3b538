#!/usr/bin/env bash
# ./run.sh               set up, build, and start the render server on 127.0.0.1:8080
# ./run.sh SCENE OUT     render one scene to an image (the course grading bot's call)
set -euo pipefail
cd "$(dirname "$0")"
source scripts/deps.sh
ensure_packages
if [ $# -ge 2 ]; then
  build_project rt-render
  exec build/bin/rt-render "$@"
fi
build_project rt-server
exec build/bin/rt-server --host 127.0.0.1 --port 8080 "$@"
