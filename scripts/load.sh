#!/usr/bin/env bash
# scripts/load.sh [DURATION_S] [RT_SERVER_BIN]
#
# Load test on loopback: starts rt-server, drives it with wrk (scripts/load.lua:
# submissions, status polls and PNG downloads at 64 connections) for
# DURATION_S seconds (default 60), samples its resident memory, then checks:
#   - no 5xx and no socket errors (429 from a full queue is expected, counted apart);
#   - every accepted job reached a terminal state (or 410: its finished
#     result was evicted, or its finished record dropped), nothing is left
#     queued or running, and the server accepted the 202s wrk saw (plus at
#     most one in flight per connection when wrk stopped);
#   - peak VmRSS stays under the configured result retention plus a fixed bound.
# Prints the figures docs/RELIABILITY.md records; exits non-zero on a failed check.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
duration="${1:-60}"
# build/ is where ./run.sh, ./test.sh and the README's cmake line build.
server_bin="${2:-$root/build/bin/rt-server}"
if [[ ! -x "$server_bin" ]]; then
  echo "load.sh: no rt-server at $server_bin: build it (cmake --build build --target rt-server) or pass its path" >&2
  exit 2
fi
connections="${RT_LOAD_CONNECTIONS:-64}"
export RT_LOAD_CONNECTIONS="$connections"
retain_bytes=$((32 << 20))
fixed_bound_mb="${RT_LOAD_FIXED_MB:-64}"
work="$(mktemp -d)"
server_pid=""
sampler_pid=""

cleanup() {
  [ -n "$sampler_pid" ] && kill "$sampler_pid" 2>/dev/null || true
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$server_pid" 2>/dev/null || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT

command -v wrk >/dev/null || { echo "load: wrk is not installed (scripts/packages.txt)" >&2; exit 1; }
[ -x "$server_bin" ] || { echo "load: no server at $server_bin" >&2; exit 1; }

"$server_bin" --host 127.0.0.1 --port 0 --render-workers 1 --render-threads 1 --queue-capacity 64 \
  --retain-results 64 --retain-bytes "$retain_bytes" --log-format json >"$work/stdout" 2>"$work/server.log" &
server_pid=$!
port=""
for _ in $(seq 100); do
  port="$(sed -n 's/^listening on http:\/\/127.0.0.1:\([0-9]*\).*/\1/p' "$work/stdout")"
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { echo "load: rt-server did not start" >&2; cat "$work/server.log" >&2; exit 1; }
url="http://127.0.0.1:$port"

# Resident memory every 200 ms, the peak kept in a file.
(
  peak=0
  while kill -0 "$server_pid" 2>/dev/null; do
    rss="$(awk '/^VmRSS:/ {print $2}' "/proc/$server_pid/status" 2>/dev/null || echo 0)"
    [ "${rss:-0}" -gt "$peak" ] && peak="$rss" && echo "$peak" >"$work/peak_kb"
    sleep 0.2
  done
) &
sampler_pid=$!

RT_LOAD_IDS="$work/ids" wrk -t2 -c"$connections" -d"${duration}s" --timeout 10s --latency \
  -s "$root/scripts/load.lua" "$url" >"$work/wrk.out" 2>&1 || true
cat "$work/wrk.out"
line="$(grep '^LOAD ' "$work/wrk.out" || true)"
[ -n "$line" ] || { echo "load: wrk printed no summary" >&2; exit 1; }

# The figures, then the checks, in Python: the ids are many and need an HTTP client.
python3 - "$url" "$work/ids" "$line" "$(cat "$work/peak_kb" 2>/dev/null || echo 0)" "$retain_bytes" "$fixed_bound_mb" <<'EOF'
import http.client, os, re, sys, time
url, ids_file, line, peak_kb, retain_bytes, fixed_mb = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6])
connections = int(os.environ.get("RT_LOAD_CONNECTIONS", "64"))
f = {k: float(v) for k, v in re.findall(r"(\w+)=([\d.]+)", line)}
host, port = url.split("//")[1].split(":")
conn = http.client.HTTPConnection(host, int(port), timeout=30)

def get(path):
    global conn
    for attempt in range(3):
        try:
            conn.request("GET", path)
            r = conn.getresponse()
            return r.status, r.read()
        except (http.client.HTTPException, OSError):
            conn.close()
            conn = http.client.HTTPConnection(host, int(port), timeout=30)
    raise SystemExit("load: the server stopped answering")

def metric(body, name):
    m = re.search(r"^" + re.escape(name) + r" ([\d.e+]+)$", body, re.M)
    return float(m.group(1)) if m else -1.0

# Drain: nothing queued or running any more.
deadline = time.time() + 120
while True:
    body = get("/metrics")[1].decode()
    busy = metric(body, 'rt_jobs{state="queued"}') + metric(body, 'rt_jobs{state="running"}')
    if busy == 0 or time.time() > deadline:
        break
    time.sleep(0.2)
ids = [l.strip() for l in open(ids_file) if l.strip()]
# Oldest first: an id's first six hex digits after the "j" are the server's job counter.
ids.sort(key=lambda i: int(i[1:7], 16) if re.fullmatch(r"j[0-9a-f]{16}", i) else 0)
# The server keeps 10,000 job records (--max-jobs) and remembers 100,000 ids
# of dropped ones (410); it drops only finished jobs, and forgets the oldest
# ids past that (404). A 404 is a lost job unless its id is that old.
horizon = 10000 + 100000 - 2 * connections
states = {}
for n, i in enumerate(ids):
    status, b = get("/v1/jobs/" + i)
    key = str(status)
    if status == 200:
        key = re.search(rb'"state":"(\w+)"', b).group(1).decode()
    elif status == 404 and n < len(ids) - horizon:
        key = "forgotten (dropped when finished, then its id too)"
    states[key] = states.get(key, 0) + 1
accepted_metric = metric(body, "rt_jobs_accepted_total")
failed_jobs = metric(body, 'rt_jobs{state="failed"}')
peak_mb = peak_kb / 1024
bound_mb = retain_bytes / 2**20 + fixed_mb
print(f"load: {f['requests']:.0f} requests in {f['seconds']:.1f} s = {f['rps']:.0f} req/s at {os.environ.get('RT_LOAD_CONNECTIONS', '64')} connections; "
      f"latency p50 {f['p50_ms']:.2f} ms, p90 {f['p90_ms']:.2f} ms, p99 {f['p99_ms']:.2f} ms, max {f['max_ms']:.1f} ms")
print(f"load: {f['submissions']:.0f} submissions: {f['accepted']:.0f} accepted (202), {f['c429']:.0f} refused with 429; "
      f"answers: {f['ok2xx']:.0f} 2xx, {f['c409']:.0f} 409 (not done yet), {f['c410']:.0f} 410 (evicted), "
      f"{f['other4xx']:.0f} other 4xx, {f['c5xx']:.0f} 5xx")
print(f"load: accepted jobs afterwards: {states}; peak RSS {peak_mb:.1f} MB (bound {bound_mb:.0f} MB = "
      f"{retain_bytes / 2**20:.0f} MB retention + {fixed_mb} MB)")
socket_errors = f["connect_errors"] + f["read_errors"] + f["write_errors"] + f["timeouts"]
lost = {k: v for k, v in states.items() if k not in ("succeeded", "failed", "cancelled", "410") and not k.startswith("forgotten")}
checks = [
    ("no 5xx", f["c5xx"] == 0, f"{f['c5xx']:.0f} answers were 5xx"),
    ("no unexpected 4xx", f["other4xx"] == 0, f"{f['other4xx']:.0f} unexpected 4xx answers"),
    ("no socket errors", socket_errors == 0, f"{socket_errors:.0f} socket errors"),
    ("jobs were accepted", f["accepted"] > 0, "no job was accepted"),
    ("every 202 carried an id", len(ids) == f["accepted"], f"{len(ids)} ids for {f['accepted']:.0f} accepted"),
    # wrk stops with up to one request per connection in flight: their answers it never counts.
    ("the server accepted what wrk saw, give or take what was in flight",
     0 <= accepted_metric - f["accepted"] <= connections,
     f"the server counted {accepted_metric:.0f} accepted, wrk saw {f['accepted']:.0f}"),
    ("nothing queued or running once drained", busy == 0, f"{busy:.0f} jobs still queued or running"),
    ("every accepted job is terminal", not lost, f"jobs not in a terminal state: {lost}"),
    ("no job failed", states.get("failed", 0) == 0 and failed_jobs <= 0, "some jobs failed"),
    ("peak RSS within the bound", peak_mb < bound_mb, f"peak RSS {peak_mb:.1f} MB over the bound {bound_mb:.0f} MB"),
]
problems = [why for _, ok, why in checks if not ok]
for p in problems: print("load: FAILED:", p)
print(f"load: {len(checks) - len(problems)} passed, {len(problems)} failed")
sys.exit(1 if problems else 0)
EOF
