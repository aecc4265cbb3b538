#!/usr/bin/env bash
# scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
#
# Builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan, the "fuzz"
# preset, into build-fuzz/) and runs each for SECONDS_PER_TARGET (default 30;
# scene_text and scene_triangles half of it each) with a 1 s timeout per
# input and a 512 MB memory limit. Fails on any crash, leak, timeout or out-of-memory; the input that did it is left under
# build-fuzz/artifacts/TARGET/ (copy it into tests/fuzz/regressions/TARGET/
# once fixed: the CTest tests fuzz.replay.* replay that folder in every build).
# The corpus grows across runs in build-fuzz/corpus/TARGET/.
#
#   scripts/fuzz.sh              # 30 s each
#   scripts/fuzz.sh 20           # as ./test.sh runs it
#   scripts/fuzz.sh 3600 http    # an hour on the HTTP request path
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
seconds="${1:-30}"
shift || true
targets=("$@")
default_set=0
if [ ${#targets[@]} -eq 0 ]; then
  targets=(scene_text scene_triangles scene_json scene_validate decode_image http gltf)
  default_set=1
fi
build="$root/build-fuzz"
log="$(mktemp)"
trap 'rm -f "$log"' EXIT

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake --preset fuzz >"$log" 2>&1 || { cat "$log" >&2; exit 1; }
fi
cmake --build --preset fuzz >"$log" 2>&1 || { cat "$log" >&2; exit 1; }

declare -A dict=([scene_text]=scene_text [scene_triangles]=scene_text [scene_json]=scene_json [scene_validate]=scene [decode_image]=image [http]=http [gltf]=gltf)
declare -A seeds=(
  [scene_text]="tests/fuzz/seeds/text tests/data/course server/examples"
  [scene_triangles]="tests/fuzz/seeds/triangles"
  [scene_json]="tests/fuzz/seeds/json tests/data/scenes tests/api/data"
  [scene_validate]="tests/fuzz/seeds/text tests/fuzz/seeds/json tests/data/course tests/data/scenes server/examples"
  [decode_image]="tests/fuzz/seeds/image tests/data/course"
  [http]="tests/fuzz/seeds/http"
  [gltf]="tests/fuzz/seeds/gltf"
)
declare -A max_len=([scene_text]=8192 [scene_triangles]=8192 [scene_json]=8192 [scene_validate]=8192 [decode_image]=65536 [http]=8192 [gltf]=16384)

# The two course-text targets share one target's time (half each), so the
# stage takes no longer for the second (scene_triangles: homework 5's
# TRIANGLE-heavy scenes).
declare -A share=([scene_text]=2 [scene_triangles]=2)

# run_target NAME: one fuzzer for its time; its exit status goes to fuzz-NAME.rc.
run_target() {
  local t="$1" corpus="$build/corpus/$1" artifacts="$build/artifacts/$1" s
  local time=$(( seconds / ${share[$t]:-1} ))
  [ "$time" -lt 1 ] && time=1
  mkdir -p "$corpus" "$artifacts"
  local seed_dirs=()
  for s in ${seeds[$t]}; do [ -d "$s" ] && seed_dirs+=("$s"); done
  [ -d "tests/fuzz/regressions/$t" ] && seed_dirs+=("tests/fuzz/regressions/$t")
  local rc=0
  # The first folder collects new inputs; the others are read-only seeds.
  "$build/bin/fuzz_$t" -max_total_time="$time" -timeout=1 -rss_limit_mb=512 -max_len="${max_len[$t]}" \
    -dict="tests/fuzz/dict/${dict[$t]}.dict" -artifact_prefix="$artifacts/" -print_final_stats=1 \
    "$corpus" "${seed_dirs[@]}" >"$build/fuzz-$t.log" 2>&1 || rc=$?
  echo "$rc" >"$build/fuzz-$t.rc"
}

# As many fuzzers at once as there are cores (RT_FUZZ_JOBS to change it):
# each is single-threaded.
jobs="${RT_FUZZ_JOBS:-$(nproc)}"
# The default set keeps the stage's budget (./test.sh's): the fuzzing time of
# five targets at SECONDS each, about 90 s on 2 cores. When more targets
# share it (gltf: the glTF decoder), each full one runs SECONDS x 5 / (their
# count in full targets): 25 s and the two text ones 12 s for seven today.
if [ "$default_set" = 1 ]; then
  halves=0
  for t in "${targets[@]}"; do halves=$(( halves + 2 / ${share[$t]:-1} )); done
  [ "$halves" -gt 10 ] && seconds=$(( seconds * 10 / halves ))
fi
running=0
for t in "${targets[@]}"; do
  rm -f "$build/fuzz-$t.rc"
  if [ "$running" -ge "$jobs" ]; then
    wait -n || true
    running=$((running - 1))
  fi
  run_target "$t" &
  running=$((running + 1))
done
wait || true

failed=0
summary=()
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  artifacts="$build/artifacts/$t"
  out="$build/fuzz-$t.log"
  rc="$(cat "$build/fuzz-$t.rc" 2>/dev/null || echo 1)"
  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$out" | tail -1)"
  speed="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$out" | tail -1)"
  cov="$(grep -o 'cov: [0-9]*' "$out" | tail -1 | cut -d' ' -f2)"
  if [ $rc -ne 0 ]; then
    failed=1
    summary+=("$t: FAILED (exit $rc) after ${execs:-?} executions; see $out and $artifacts/")
    grep -E "ERROR: |SUMMARY: |^==[0-9]+== ?ERROR|runtime error|property failed|Test unit written" "$out" | head -20 >&2 || true
  else
    summary+=("$t: ${execs:-?} executions in $(( seconds / ${share[$t]:-1} )) s (${speed:-?}/s), coverage ${cov:-?} edges, corpus $(ls "$corpus" | wc -l) inputs, no crash")
  fi
done
printf 'fuzz: %s\n' "${summary[@]}"
exit $failed
