# rt-server in a container: built on debian:bookworm with the packages of
# scripts/packages.txt (the list ./run.sh and ./test.sh install, so the image
# stays in step with them), run on debian:bookworm-slim with only the shared
# libraries the binaries link. Build from the repository root:
#
#   docker build -f docker/Dockerfile -t rt-server .
#   docker run --init -p 8080:8080 rt-server                   # in-process queue
#   docker run --init rt-server --worker-only --redis redis://redis:6379
#
# docker/compose.yaml runs Redis, two servers and two workers behind one port.

FROM debian:bookworm AS build
COPY scripts/packages.txt /tmp/packages.txt
# Every package of the list but the browser-test section (Chromium, Node.js):
# those drive the frontend tests, not the build.
RUN apt-get update \
 && awk '/^#/ { skip = /browser/; next } NF && !skip { print $1 }' /tmp/packages.txt \
    | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# Out of tree (/build): a build/ directory that came in with the context (a
# builder that ignores .dockerignore) cannot leave its CMakeCache.txt in the way.
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
 && cmake --build /build -j"$(nproc)" --target rt-server rt-render
# The runtime packages: whatever owns the shared libraries the binaries load.
RUN mkdir -p /out \
 && for lib in $(ldd /build/bin/rt-server /build/bin/rt-render | awk '/=>/ { print $3 }' | sort -u); do \
      dpkg -S "$lib" 2>/dev/null || dpkg -S "$(readlink -f "$lib")" 2>/dev/null || true; \
    done | cut -d: -f1 | sort -u > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt

FROM debian:bookworm-slim
COPY --from=build /out/runtime-packages.txt /tmp/runtime-packages.txt
# curl only for the HEALTHCHECK. uid 10001 is outside the system range
# (useradd --system with it warns), so a plain user without a home.
RUN apt-get update \
 && xargs -a /tmp/runtime-packages.txt apt-get install -y --no-install-recommends curl \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && useradd --uid 10001 --no-create-home --shell /usr/sbin/nologin rt
COPY --from=build /build/bin/rt-server /build/bin/rt-render /usr/local/bin/
COPY docker/healthcheck.sh /usr/local/bin/rt-healthcheck
COPY server/web /usr/share/rt/web
COPY server/examples /usr/share/rt/examples
ENV RT_HOST=0.0.0.0 \
    RT_PORT=8080 \
    RT_LOG_FORMAT=json \
    RT_WEB_DIR=/usr/share/rt/web \
    RT_EXAMPLES_DIR=/usr/share/rt/examples
USER rt
EXPOSE 8080
# rt-server drains on SIGTERM (new jobs 503, running ones finish within
# --grace-seconds; with --redis it hands its renders to another server).
# It blocks SIGTERM and waits for it on one thread, which works as PID 1 too;
# `--init` / compose's `init: true` adds zombie reaping on top.
STOPSIGNAL SIGTERM
# The check finds the port rt-server listens on (docker run ... --port 9000
# works too), not ${RT_PORT}.
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD ["/usr/local/bin/rt-healthcheck"]
ENTRYPOINT ["/usr/local/bin/rt-server"]
