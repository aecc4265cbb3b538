#!/usr/bin/env bash
# scripts/gltf_probe.sh [MODELS_DIR]
#
# Lists how rt-render takes every .gltf and .glb under MODELS_DIR (default:
# Debian's assimp-testmodels, /usr/share/assimp/models/glTF2): each rendered
# at 32x24 on 2 threads into a scratch file, one line a file, then the counts:
#
#   ok     REL  (warnings: N)
#   error  REL: the first error rt-render gave (exit 2: the scene is refused)
#   FAIL   REL: exit status S: what rt-render said (any other exit: its own
#          failure, such as a crash, which no scene should cause)
#
# A listing for looking over the decoder, not a test: the models that must
# decode and the errors the broken ones must give are pinned by
# tests/api/codecs/gltf/gltf_scene_test.cpp. Exits 1 when a run failed, else 0.
# RT_RENDER names the binary (default: build/bin/rt-render; build the target
# rt-render first).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
models="${1:-/usr/share/assimp/models/glTF2}"
render="${RT_RENDER:-$root/build/bin/rt-render}"
[ -x "$render" ] || { echo "gltf_probe: no rt-render at $render (build the rt-render target or set RT_RENDER)" >&2; exit 2; }
[ -d "$models" ] || { echo "gltf_probe: no folder $models (apt-get install assimp-testmodels)" >&2; exit 2; }

scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
ok=0 refused=0 failed=0
while IFS= read -r -d '' file; do
  rel="${file#"$models"/}"
  rc=0
  "$render" "$file" "$scratch/out.ppm" --size 32x24 --threads 2 2>"$scratch/err" || rc=$?
  case "$rc" in
    0)
      ok=$((ok + 1))
      printf 'ok     %s  (warnings: %d)\n' "$rel" "$(grep -c ': warning: ' "$scratch/err" || true)" ;;
    2)
      refused=$((refused + 1))
      first="$(grep -m1 ': error: ' "$scratch/err" || head -n1 "$scratch/err")"
      printf 'error  %s: %s\n' "$rel" "${first#"$file": error: }" ;;
    *)
      failed=$((failed + 1))
      printf 'FAIL   %s: exit status %d: %s\n' "$rel" "$rc" "$(head -n1 "$scratch/err")" ;;
  esac
done < <(find "$models" -type f \( -name '*.gltf' -o -name '*.glb' \) -print0 | LC_ALL=C sort -z)
printf '%d ok, %d refused, %d failed (%s)\n' "$ok" "$refused" "$failed" "$models"
[ "$failed" -eq 0 ]
