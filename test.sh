#!/usr/bin/env bash
# Installs what the tests need, builds, and runs every test in four stages:
#   main  unit, golden-image, server integration, Redis cluster, load (wrk,
#         10 s), fuzz-regression replay and browser tests (build/)
#   fuzz  each libFuzzer target for 20 s (the two course-text ones 10 s), one per core (build-fuzz/, clang)
#   asan  the unit and server tests under ASan + UBSan (build-asan/)
#   tsan  the same under ThreadSanitizer (build-tsan/)
# Each stage prints how long it took; a failed stage does not stop the
# others, and the script fails if any did. About 33 min on 2 cores from
# a clean clone (README: "Testing").
#
#   ./test.sh                        every stage
#   ./test.sh -L server              extra arguments go to the main ctest run
#   RT_TEST_STAGES=main ./test.sh    some stages only
set -euo pipefail
cd "$(dirname "$0")"
source scripts/deps.sh

# Each stage's output also goes to test-logs/STAGE.log, and the summary at
# the end repeats what a failed stage said of its failure: a CI system that
# keeps only the tail of the output still shows which test failed and why.
logs="$PWD/test-logs"
rm -rf "$logs"
mkdir -p "$logs"
summary=()
failed_stages=()

# stage KEY NAME COMMAND...: runs it, then prints its wall time.
stage() {
  local key="$1" name="$2" t0=$SECONDS rc=0
  shift 2
  echo "== $name" >&2
  "$@" 2>&1 | tee "$logs/$key.log" || rc=$?
  local line="== $name: $((SECONDS - t0)) s$([ $rc -eq 0 ] || echo ", FAILED (exit $rc)")"
  echo "$line" >&2
  summary+=("$line")
  [ $rc -eq 0 ] || failed_stages+=("$key")
  return $rc
}

# What a failed stage's log says of its failures: ctest's list of failed
# tests and their assertion lines, sanitizer and fuzzer reports (else, as
# for a failed build, its last lines).
failure_lines() {
  grep -E -A12 "tests FAILED:|sanitizer reports:|FAILED \(exit|Failure\b|ERROR: (Address|Leak|Thread|Undefined|libFuzzer)|runtime error:|SUMMARY: |\*\*\*(Failed|Timeout|Exception)" \
    "$1" | head -120 || true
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
    main) stage main "main: build and every test (build/)" main_tests "$@" || failed=1 ;;
    fuzz) stage fuzz "fuzz: each target 20 s (build-fuzz/)" fuzz_tests || failed=1 ;;
    asan) stage asan "asan: ASan + UBSan, unit and server tests (build-asan/)" sanitizer_tests asan || failed=1 ;;
    tsan) stage tsan "tsan: ThreadSanitizer, unit and server tests (build-tsan/)" sanitizer_tests tsan || failed=1 ;;
    *) echo "unknown stage '$s' (main fuzz asan tsan)" >&2; failed=1 ;;
  esac
done
echo "== summary (logs in test-logs/)" >&2
printf '%s\n' "${summary[@]}" >&2
for key in "${failed_stages[@]}"; do
  echo "== what the $key stage reported:" >&2
  lines="$(failure_lines "$logs/$key.log")"
  if [ -n "$lines" ]; then echo "$lines" >&2; else tail -n 40 "$logs/$key.log" >&2; fi
done
exit $failed
