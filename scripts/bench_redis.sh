#!/usr/bin/env bash
# A benchmark, not a test: throughput of a 100-job batch through the shared
# Redis queue with 1, 2 and 4 `rt-server --worker-only` processes, against
# the in-process queue, and the per-tile overhead of the Redis path.
#
#   scripts/bench_redis.sh [BUILD_DIR]      (default: build; needs rt-server)
#   JOBS=100 KINDS="heavy tiny"              (the defaults)
#
# Everything runs on loopback: its own redis-server on a free port, one
# accepting server (rendering nothing itself in the Redis runs, so the worker
# count is the only variable), N workers with one tile thread each. Jobs are
# distinct scenes (no sharing). Prints a Markdown table (docs/SCALE_OUT.md).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${1:-build}"
BIN="$BUILD/bin/rt-server"
[ -x "$BIN" ] || { echo "no $BIN: build first (cmake --build $BUILD)" >&2; exit 1; }
command -v redis-server >/dev/null || { echo "redis-server is not installed" >&2; exit 1; }
JOBS="${JOBS:-100}"
WORK="$(mktemp -d)"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  sleep 0.5
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$WORK"
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# Starts rt-server with the given args; sets $port once it listens.
start_server() {
  local log="$WORK/server.$RANDOM.log" out="$WORK/out.$RANDOM"
  "$BIN" --host 127.0.0.1 --port 0 --log-format json --queue-capacity 1000 --retain-results 1000 "$@" >"$out" 2>"$log" &
  PIDS+=($!)
  for _ in $(seq 100); do
    if grep -q "listening on" "$out" 2>/dev/null; then port=$(sed -n 's/.*:\([0-9]*\)$/\1/p' "$out"); return; fi
    sleep 0.05
  done
  echo "rt-server did not start: $(cat "$log")" >&2; exit 1
}

start_worker() {
  local out="$WORK/w.$RANDOM"
  "$BIN" --worker-only --redis "$1" --tile-workers 1 --log-format json >"$out" 2>"$WORK/worker.$RANDOM.log" &
  PIDS+=($!)
  for _ in $(seq 100); do grep -q "worker ready" "$out" 2>/dev/null && return; sleep 0.05; done
  echo "worker did not start" >&2; exit 1
}

stop_all() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  PIDS=()
}

# Submits the batch to the server on port $1 (scene kind $2: heavy | tiny;
# scene numbers from $3) and waits for all of it; prints the seconds.
run_batch() {
  python3 - "$1" "$2" "$JOBS" "${3:-0}" <<'PY'
import json, sys, threading, time, urllib.request
port, kind, jobs, first = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
base = "http://127.0.0.1:%d" % port
def scene(i):
    if kind == "tiny":  # next to no pixels: the time is the queue's overhead
        return ("DIMENSIONS 64 48\nRAY_DEPTH 2\nBG_COLOR 0.2 0.3 %.6f\nAMBIENT_LIGHT 0.1 0.1 0.1\n"
                "CAMERA_POSITION 0 1 3\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\nCAMERA_FOV_X 1.2\n"
                "NEW_LIGHT\nLIGHT_DIRECTION 0.3 1 0.5\nLIGHT_INTENSITY 1 1 1\n"
                "NEW_PRIMITIVE\nELLIPSOID 1 1 1\nPOSITION 0 1 -1\nCOLOR 1 0.5 0.25\n") % (0.5 + i * 1e-4)
    s = ("DIMENSIONS 320 240\nRAY_DEPTH 10\nBG_COLOR 0.5 0.5 %.6f\nAMBIENT_LIGHT 0.1 0.1 0.1\n"
         "CAMERA_POSITION 0 3 3\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 0.8 -0.6\nCAMERA_FORWARD 0 -0.6 -0.8\nCAMERA_FOV_X 1.3\n"
         "NEW_LIGHT\nLIGHT_DIRECTION 0.3 1 0.5\nLIGHT_INTENSITY 1 1 1\n"
         "NEW_LIGHT\nLIGHT_DIRECTION -0.5 1 0.2\nLIGHT_INTENSITY 0.5 0.5 0.5\n"
         "NEW_PRIMITIVE\nPLANE 0 1 0\nCOLOR 0.3 0.3 0.3\nMETALLIC\n") % (0.5 + i * 1e-4)
    for a in range(7):
        for b in range(7):
            s += "NEW_PRIMITIVE\nELLIPSOID 0.33 0.33 0.33\nPOSITION %g 0.35 %g\nCOLOR 0.9 0.7 0.5\n%s" % (
                (a - 3) * 0.7, -b * 0.7, "DIELECTRIC\nIOR 1.5\n" if (a + b) % 2 == 0 else "METALLIC\n")
    return s
def post(body):
    r = urllib.request.Request(base + "/v1/jobs", data=body.encode(), method="POST", headers={"Content-Type": "text/plain"})
    with urllib.request.urlopen(r) as f:
        return json.load(f)["id"]
ids, lock = [], threading.Lock()
t0 = time.time()
def submit(k):
    for i in range(k, jobs, 8):
        jid = post(scene(first + i))
        with lock: ids.append(jid)
threads = [threading.Thread(target=submit, args=(k,)) for k in range(8)]
for t in threads: t.start()
for t in threads: t.join()
while True:
    with urllib.request.urlopen(base + "/v1/jobs?limit=1000") as f:
        js = json.load(f)["jobs"]
    mine = set(ids)
    js = [j for j in js if j["id"] in mine]
    done = sum(1 for j in js if j["state"] in ("succeeded", "failed", "cancelled"))
    if done >= jobs: break
    if time.time() - t0 > 600: sys.exit("batch timed out")
    time.sleep(0.05)
elapsed = time.time() - t0
failed = sum(1 for j in js if j["state"] != "succeeded")
if failed: sys.exit("%d jobs did not succeed" % failed)
print("%.3f" % elapsed)
PY
}

# Tiles of the batch, from the accepting server's log past line $1 (Redis runs).
tiles_in_log() { tail -n +"$(($1 + 1))" "$WORK"/server.*.log | python3 -c '
import json, sys
n = 0
for line in sys.stdin:
    try: r = json.loads(line)
    except ValueError: continue
    if r.get("event") == "job" and "tiles" in r and not r.get("shared"): n += r["tiles"]
print(n)'; }

# The workers' own account (their stop log): ms per tile spent beyond render_rect.
overhead_in_logs() { cat "$WORK"/worker.*.log | python3 -c '
import json, sys
tiles = ms = 0.0
for line in sys.stdin:
    try: r = json.loads(line)
    except ValueError: continue
    if r.get("event") == "tile_stats":
        tiles += r["tiles"]; ms += r["overhead_ms_per_tile"] * r["tiles"]
print("%.2f" % (ms / tiles) if tiles else "-")'; }

row() { printf '| %-44s | %8s | %8s | %6s | %16s |\n' "$1" "$2" "$3" "$4" "$5"; }

for kind in ${KINDS:-heavy tiny}; do
  echo
  echo "### $kind batch ($JOBS jobs$([ $kind = heavy ] && echo ', 320x240, 50 glass/mirror spheres, depth 10' || echo ', 64x48, depth 2: almost no pixels'))"
  echo
  row "queue" "seconds" "jobs/s" "tiles" "Redis ms / tile"
  row "---" "---:" "---:" "---:" "---:"
  declare -A local_s=()
  for threads in 1 2; do
    start_server --render-workers "$threads" --render-threads 1
    s=$(run_batch "$port" "$kind")
    local_s[$threads]=$s
    row "in-process, $threads render worker(s) x 1 thread" "$s" "$(python3 -c "print('%.1f' % ($JOBS/$s))")" "-" "-"
    stop_all
    rm -f "$WORK"/server.*.log
  done
  for workers in 1 2 4; do
    rport=$(free_port)
    redis-server --port "$rport" --bind 127.0.0.1 --save '' --appendonly no --logfile "$WORK/redis.log" &
    PIDS+=($!)
    sleep 0.3
    url="redis://127.0.0.1:$rport"
    start_server --redis "$url" --tile-workers 0
    for _ in $(seq "$workers"); do start_worker "$url"; done
    # Warm-up: the workers measure the per-pixel cost that sizes tiles.
    JOBS=4 run_batch "$port" "$kind" 9000 >/dev/null
    sleep 1.2  # the servers read the measurement once a second
    skip=$(cat "$WORK"/server.*.log | wc -l)
    s=$(run_batch "$port" "$kind")
    tiles=$(tiles_in_log "$skip")
    if [ "$workers" = 1 ]; then
      overhead_ms=$(python3 -c "print('%.2f' % ((float('$s') - float('${local_s[1]}')) * 1000 / max(1, int('$tiles'))))")
    fi
    stop_all
    row "Redis, $workers worker process(es) x 1 tile thread" "$s" "$(python3 -c "print('%.1f' % ($JOBS/$s))")" "$tiles" "$(overhead_in_logs)"
    rm -f "$WORK"/server.*.log "$WORK"/worker.*.log
  done
  echo
  echo "Batch time, Redis with 1 worker minus in-process with 1 thread, per tile: $overhead_ms ms."
done
