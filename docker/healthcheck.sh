#!/bin/sh
# The container's HEALTHCHECK: GET /healthz on the port rt-server really
# listens on, whatever --port or RT_PORT said. The container has its own
# network namespace, so the listening TCP sockets in /proc/net/tcp{,6} are
# rt-server's (state 0A = LISTEN; the local port is hex after the colon).
set -u
ports=$(awk 'FNR > 1 && $4 == "0A" { split($2, a, ":"); print a[2] }' /proc/net/tcp /proc/net/tcp6 2>/dev/null | sort -u)
[ -n "$ports" ] || { echo "rt-server listens on no TCP port" >&2; exit 1; }
for hex in $ports; do
  port=$(printf '%d' "0x$hex")
  if curl -fsS --max-time 2 "http://127.0.0.1:$port/healthz" >/dev/null 2>&1; then
    exit 0
  fi
done
echo "no /healthz answered on port(s): $(for h in $ports; do printf '%d ' "0x$h"; done)" >&2
exit 1
