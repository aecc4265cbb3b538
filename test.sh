#!/usr/bin/env bash
# Installs what the tests need, builds, and runs every test through CTest:
# unit, golden-image, server integration and browser tests.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/deps.sh
ensure_packages
build_project
ctest --test-dir build --output-on-failure -j"$(nproc)" "$@"
