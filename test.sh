#!/usr/bin/env bash
# Installs what the tests need, builds, and runs every test through CTest:
# unit, golden-image, server integration and browser tests.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/deps.sh
ensure_packages
build_project
# Browser tests drive Debian's chromium through playwright-core from npm.
if [ -f tests/browser/package.json ]; then
  (cd tests/browser && { [ -d node_modules/playwright-core ] || npm ci --no-audit --no-fund --loglevel=error >&2; })
fi
ctest --test-dir build --output-on-failure -j"$(nproc)" "$@"
