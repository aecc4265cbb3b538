#!/usr/bin/env bash
# Installs what the tests need, builds, and runs every test in four stages:
#   main  unit, golden-image, server integration, Redis cluster, load (wrk,
#         10 s), fuzz-regression replay and browser tests (build/)
#   fuzz  each libFuzzer target for 20 s (the two course-text ones 10 s), one per core (build-fuzz/, clang)
#   asan  the unit and server tests under ASan + UBSan (build-asan/)
#   tsan  the same under ThreadSanitizer (build-tsan/)
# Each stage prints how long it took; a failed stage does not stop the
# others, and the script fails if any did. About 39 min on 2 cores from
# a clean clone (README: "Testing").
#
#   ./test.sh                        every stage
#   ./test.sh -L server              extra arguments go to the main ctest run
#   RT_TEST_STAGES=main ./test.sh    some stages only
set -euo pipefail
cd "$(dirname "$0")"
source scripts/deps.sh

# stage NAME COMMAND...: runs it, then prints its wall time.
stage() {
  local name="$1" t0=$SECONDS rc=0
  shift
  echo "== $name" >&2
  "$@" || rc=$?
  echo "== $name: $((SECONDS - t0)) s$([ $rc -eq 0 ] || echo ", FAILED (exit $rc)")" >&2
  return $rc
}

main_tests() {
  build_project
  # Browser tests drive Debian's chromium through playwright-core from npm.
  if [ -f tests/browser/package.json ]; then
    (cd tests/browser && { [ -d node_modules/playwright-core ] || npm ci --no-audit --no-fund --loglevel=error >&2; })
  fi
  # The OpenAPI lint (openapi.redocly_lint) runs the Redocly CLI pinned there.
  if [ -f tests/api/package.json ]; then
    (cd tests/api && { [ -d node_modules/@redocly/cli ] || npm ci --no-audit --no-fund --loglevel=error >&2; })
  fi
  ctest --test-dir build --output-on-failure -j"$(nproc)" "$@"
}

fuzz_tests() {
  scripts/fuzz.sh 20
}

# sanitizer_tests PRESET [CTEST ARGS...]: builds the preset and runs its test
# preset. Every sanitizer report of every process (the test binaries and the
# servers they start) goes to build-PRESET/sanitizer-logs/ and fails the stage,
# even when the process that had it exited 0.
sanitizer_tests() {
  local preset="$1" dir="build-$1" log rc=0
  shift
  log="$(mktemp)"
  if [ ! -f "$dir/CMakeCache.txt" ]; then
    cmake --preset "$preset" >"$log" 2>&1 || { cat "$log" >&2; rm -f "$log"; return 1; }
  fi
  cmake --build --preset "$preset" >"$log" 2>&1 || { cat "$log" >&2; rm -f "$log"; return 1; }
  rm -f "$log"
  rm -rf "$dir/sanitizer-logs"
  mkdir -p "$dir/sanitizer-logs"
  ctest --preset "$preset" "$@" || rc=$?
  if compgen -G "$dir/sanitizer-logs/*" >/dev/null; then
    echo "$preset: sanitizer reports:" >&2
    head -c 20000 "$dir"/sanitizer-logs/* >&2
    rc=1
  fi
  return $rc
}

ensure_packages
failed=0
for s in ${RT_TEST_STAGES:-main fuzz asan tsan}; do
  case "$s" in
    main) stage "main: build and every test (build/)" main_tests "$@" || failed=1 ;;
    fuzz) stage "fuzz: each target 20 s (build-fuzz/)" fuzz_tests || failed=1 ;;
    asan) stage "asan: ASan + UBSan, unit and server tests (build-asan/)" sanitizer_tests asan || failed=1 ;;
    tsan) stage "tsan: ThreadSanitizer, unit and server tests (build-tsan/)" sanitizer_tests tsan || failed=1 ;;
    *) echo "unknown stage '$s' (main fuzz asan tsan)" >&2; failed=1 ;;
  esac
done
exit $failed
