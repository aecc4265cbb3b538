# Redis, two servers and two workers behind one port (http://localhost:8080).
#   docker compose -f docker/compose.yaml up --build
# See docs/SCALE_OUT.md. The servers take jobs and render tiles too; the
# workers only render tiles (and take over assembling the renders of a
# server that died).

x-rt: &rt
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: rt-server:latest
  init: true
  restart: unless-stopped
  stop_grace_period: 40s   # rt-server's --grace-seconds (30) and some
  depends_on:
    redis:
      condition: service_healthy
  environment:
    RT_REDIS: redis://redis:6379
    RT_CLAIM_IDLE_MS: "5000"
    RT_LEASE_MS: "3000"

services:
  redis:
    image: redis:7.0-bookworm
    # Append-only file: a Redis restart keeps jobs, results and queued tiles.
    command: ["redis-server", "--appendonly", "yes", "--save", ""]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 2s
      retries: 10
    restart: unless-stopped

  server1:
    <<: *rt
  server2:
    <<: *rt

  worker1:
    <<: *rt
    command: ["--worker-only"]
    healthcheck:
      disable: true   # no HTTP port; compose restarts it if it exits
  worker2:
    <<: *rt
    command: ["--worker-only"]
    healthcheck:
      disable: true

  front:
    image: nginx:1.25-bookworm
    ports:
      - "8080:8080"
    volumes:
      - ./nginx.conf:/etc/nginx/conf.d/default.conf:ro
    depends_on:
      - server1
      - server2
    restart: unless-stopped

volumes:
  redis-data:
