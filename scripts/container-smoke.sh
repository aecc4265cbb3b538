#!/usr/bin/env bash
# scripts/container-smoke.sh: the container, built and run for real.
#
# Builds the image of docker/Dockerfile with podman (or docker, if that is
# what runs here: RT_CONTAINER=docker), starts it on a port other than its
# default (so the HEALTHCHECK must follow the real port), waits until it is
# healthy, renders tests/data/course/practice1.txt through POST /v1/render
# and checks the PNG's size, stops it with SIGTERM and checks that it drained
# (the "drain" and "exit" log records) and exited 0.
#
# Not part of ./test.sh: a cold build takes minutes and needs a container
# runtime that can run here (rootful podman or a docker daemon) and the
# debian:bookworm and debian:bookworm-slim base images (pulled, or made with
# debootstrap where no registry is reachable).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
engine="${RT_CONTAINER:-podman}"
image="${RT_IMAGE:-rt-server:smoke}"
port="${RT_SMOKE_PORT:-18093}"
name="rt-smoke-$$"

command -v "$engine" >/dev/null || { echo "container-smoke: no $engine (apt-get install podman)" >&2; exit 2; }
"$engine" info >/dev/null 2>&1 || { echo "container-smoke: $engine cannot run here ($engine info failed)" >&2; exit 2; }

cleanup() { "$engine" rm -f "$name" >/dev/null 2>&1 || true; }
trap cleanup EXIT

echo "== build $image"
start=$(date +%s)
"$engine" build -f "$root/docker/Dockerfile" -t "$image" "$root"
echo "built in $(( $(date +%s) - start )) s; size: $("$engine" image inspect "$image" --format '{{.Size}}') bytes"

echo "== run on port $port (not RT_PORT's 8080: the health check must follow --port)"
"$engine" run -d --name "$name" -p "127.0.0.1:$port:$port" "$image" --port "$port" >/dev/null

healthy=""
for _ in $(seq 1 60); do
  if "$engine" healthcheck run "$name" >/dev/null 2>&1 ||
     [[ "$("$engine" inspect "$name" --format '{{.State.Health.Status}}' 2>/dev/null)" == healthy ]]; then
    healthy=yes
    break
  fi
  sleep 1
done
[[ -n "$healthy" ]] || { "$engine" logs "$name" >&2; echo "container-smoke: never healthy" >&2; exit 1; }
echo "healthy"

echo "== render practice1 through it"
out="$(mktemp --suffix=.png)"
code=$(curl -s -o "$out" -w '%{http_code}' -X POST -H 'Content-Type: text/plain' \
  --data-binary @"$root/tests/data/course/practice1.txt" "http://127.0.0.1:$port/v1/render")
[[ "$code" == 200 ]] || { echo "container-smoke: /v1/render answered $code" >&2; exit 1; }
# PNG signature, then the IHDR's width and height (big-endian, bytes 16..23).
sig=$(head -c 8 "$out" | od -An -tx1 | tr -d ' \n')
[[ "$sig" == 89504e470d0a1a0a ]] || { echo "container-smoke: not a PNG" >&2; exit 1; }
size=$(od -An -tu1 -j16 -N8 "$out" | awk '{ printf "%dx%d", ($1*2^24+$2*2^16+$3*2^8+$4), ($5*2^24+$6*2^16+$7*2^8+$8) }')
want=$(awk '$1 == "DIMENSIONS" { printf "%dx%d", $2, $3; exit }' "$root/tests/data/course/practice1.txt")
[[ "$size" == "$want" ]] || { echo "container-smoke: PNG is $size, the scene says $want" >&2; exit 1; }
echo "rendered $size ($(stat -c %s "$out") bytes)"
rm -f "$out"

echo "== stop (SIGTERM) and check the drain"
"$engine" stop -t 40 "$name" >/dev/null
status=$("$engine" inspect "$name" --format '{{.State.ExitCode}}')
logs=$("$engine" logs "$name" 2>&1)
grep -q '"event":"drain"' <<<"$logs" || { echo "$logs" >&2; echo "container-smoke: no drain record" >&2; exit 1; }
grep -q '"event":"exit"' <<<"$logs" || { echo "$logs" >&2; echo "container-smoke: no exit record" >&2; exit 1; }
[[ "$status" == 0 ]] || { echo "container-smoke: exit code $status" >&2; exit 1; }
echo "drained and exited 0"
echo "container-smoke: ok"
