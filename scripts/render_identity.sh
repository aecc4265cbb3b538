#!/usr/bin/env bash
# Renders a fixed set of scenes with every integrator to linear float images
# (PFM), so that a refactoring can prove it changed no render:
#   scripts/render_identity.sh BIN_DIR OUT_DIR      # e.g. build/bin /tmp/after
#   cmp -s each file of two OUT_DIRs (scripts/render_identity.sh --compare A B)
# The set: every course scene of tests/data/course and tests/data/bench with
# the whitted, flat and path integrators (path at 4 samples a pixel, seed 7),
# 4-sample anti-aliasing, both depth-limit colours, the course glTF scenes
# (homeworks 6-7, when ../shared is there) and the example glTF.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${1:-}" = "--compare" ]; then
  a="$2" b="$3" same=0 differ=0
  for f in "$a"/*.pfm; do
    n="$(basename "$f")"
    if cmp -s "$f" "$b/$n"; then same=$((same + 1)); else differ=$((differ + 1)); echo "differs: $n"; fi
  done
  echo "$same identical, $differ differ"
  [ "$differ" -eq 0 ]
  exit
fi
bin="$1" out="$2"
mkdir -p "$out"
r() {  # NAME SCENE ARGS...
  local name="$1" scene="$2"
  shift 2
  "$bin/rt-render" "$scene" "$out/$name.pfm" --threads 2 "$@" 2>/dev/null || echo "failed: $name" >&2
}
for s in "$root"/tests/data/course/*.txt "$root"/tests/data/bench/*.txt; do
  n="$(basename "$s" .txt)"
  [ "$n" = SOURCES ] && continue
  case "$n" in practice5_dragon_10k|stress-10k) small=(--samples 1) ;; *) small=() ;; esac
  r "$n.whitted" "$s" --integrator whitted
  r "$n.whitted-black" "$s" --integrator whitted --depth-limit-color black
  r "$n.flat" "$s" --integrator flat
  r "$n.path4" "$s" --integrator path --samples 4 --seed 7
done
r practice2.aa4 "$root/tests/data/course/practice2.txt" --samples 4 --seed 3
r practice2-json.whitted "$root/tests/data/scenes/practice2.json"
g="$root/../shared/scenes/course/lisyarus-official/gltf"
for s in "$g"/*.gltf "$root/server/examples/mesh-cube.gltf"; do
  [ -f "$s" ] || continue
  n="$(basename "$s" .gltf)"
  r "$n.gltf-path4" "$s" --size 256x192 --samples 4 --seed 7
  r "$n.gltf-whitted" "$s" --size 256x192 --integrator whitted
done
ls "$out" | wc -l
