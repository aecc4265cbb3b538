// rt-server: the render service of API.md on cpp-httplib, with the embedded
// in-process job queue (or the shared Redis one: --redis, --worker-only).
// SIGTERM / SIGINT drain it: new jobs get 503, running ones may finish within
// the grace period, the rest are cancelled, exit 0.

#include <httplib.h>
#include <pthread.h>
#include <signal.h>

#include <dirent.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <thread>

#include "api/http/http_api.h"
#include "server/http/config.h"
#include "server/http/http_server.h"
#include "server/jobs/local_job_service.h"
#include "server/http/log.h"
#include "server/jobs/redis_job_service.h"

namespace {

// cpp-httplib 0.11 listens with a backlog of 5: a burst of new connections
// overflows it, the kernel drops handshakes and clients see read errors.
// Linux lets listen() be called again on a listening socket to raise the
// backlog, so find our listening socket by its port and do that.
void raise_listen_backlog(int port, int backlog) {
  DIR* dir = opendir("/proc/self/fd");
  if (dir == nullptr) return;
  while (dirent* e = readdir(dir)) {
    const int fd = std::atoi(e->d_name);
    if (fd <= 2) continue;
    int listening = 0;
    socklen_t len = sizeof listening;
    if (getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &len) != 0 || listening == 0) continue;
    sockaddr_storage addr{};
    socklen_t alen = sizeof addr;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &alen) != 0) continue;
    int p = -1;
    if (addr.ss_family == AF_INET) p = ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
    if (addr.ss_family == AF_INET6) p = ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
    if (p == port) ::listen(fd, backlog);
  }
  closedir(dir);
}

// Blocks SIGTERM and SIGINT in the calling thread, to be sigwait()ed for by
// one thread only: called before any other thread starts, so every thread
// inherits the mask. Ignores SIGPIPE. The set blocked.
sigset_t block_stop_signals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  signal(SIGPIPE, SIG_IGN);
  return signals;
}

const char* signal_name(int sig) { return sig == SIGTERM ? "SIGTERM" : "SIGINT"; }

// --worker-only: no HTTP; renders tiles (and takes over assembly of orphaned
// renders) until SIGTERM / SIGINT.
int run_worker(rt::server::RedisJobService& redis, const sigset_t& signals, rt::server::Log& log) {
  std::printf("worker ready: %s, %d tile threads, process %s\n", redis.redis_url().c_str(), redis.tile_threads(),
              redis.process_id().c_str());
  std::fflush(stdout);
  int sig = 0;
  sigwait(&signals, &sig);
  log.write({{"event", "stop"}, {"signal", signal_name(sig)}});
  redis.cancel_all_and_stop();
  log.write({{"event", "exit"}});
  return 0;
}

// The HTTP server's threads and timeouts. Idle keep-alive connections wait
// without a thread (server/http/http_server.h); each costs a descriptor, so
// they are capped at half the raised limit.
rt::server::HttpServerOptions http_options(const rt::server::ServerConfig& cfg) {
  rt::server::HttpServerOptions http;
  http.threads = static_cast<std::size_t>(cfg.http_threads + cfg.api.max_streams);
  http.max_idle = std::max<std::size_t>(64, rt::server::raise_open_files_limit() / 2);
  return http;
}

void set_limits(rt::server::HttpServer& svr, const rt::server::ServerConfig& cfg) {
  svr.set_read_timeout(cfg.read_timeout_s, 0);
  svr.set_write_timeout(cfg.write_timeout_s, 0);
  svr.set_keep_alive_timeout(cfg.keep_alive_s);
  svr.set_keep_alive_max_count(1000);
  svr.set_payload_max_length(cfg.api.max_body_bytes);
  svr.set_tcp_nodelay(true);
}

// Binds cfg.host:cfg.port (any free port for port 0); the port, or -1.
int bind_port(rt::server::HttpServer& svr, const rt::server::ServerConfig& cfg) {
  if (cfg.port == 0) return svr.bind_to_any_port(cfg.host);
  return svr.bind_to_port(cfg.host, cfg.port) ? cfg.port : -1;
}

// On SIGTERM / SIGINT: new jobs get 503, running ones may finish within the
// grace period, the rest are cancelled; then the server stops.
void drain_and_stop(int sig, rt::api::JobService& jobs, rt::server::HttpServer& svr,
                    const rt::server::ServerConfig& cfg, rt::server::Log& log) {
  log.write({{"event", "drain"}, {"signal", signal_name(sig)}, {"grace_s", cfg.grace_s}});
  jobs.begin_drain();
  const bool idle = jobs.wait_idle(std::chrono::steady_clock::now() + std::chrono::seconds(cfg.grace_s));
  jobs.cancel_all_and_stop();
  // Requests already being answered (a synchronous render whose job just
  // finished, a download) get a moment to be written before the sockets close.
  const auto answer_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (std::chrono::steady_clock::now() < answer_deadline) {
    const auto st = svr.stats();
    if (st.busy == 0 && st.queued == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  log.write({{"event", "stop"}, {"finished_in_grace", idle}});
  svr.stop();
}

}  // namespace

int main(int argc, char** argv) {
  std::string error;
  bool help = false;
  auto parsed = rt::server::parse_server_config(argc, argv, error, help);
  if (help) {
    std::cout << rt::server::server_usage();
    return 0;
  }
  if (!parsed) {
    std::cerr << "rt-server: " << error << "\n" << rt::server::server_usage();
    return 1;
  }
  rt::server::ServerConfig cfg = std::move(*parsed);
  const sigset_t signals = block_stop_signals();

  auto log = std::make_shared<rt::server::Log>(cfg.log_format);
  auto log_fn = [log](const nlohmann::json& r) { log->write(r); };
  cfg.queue.log = log_fn;
  cfg.api.log = log_fn;

  // The in-process queue, or with --redis the shared one (server/jobs/redis_job_service.h).
  std::unique_ptr<rt::api::JobService> service;
  if (cfg.redis_url.empty()) {
    service = std::make_unique<rt::server::LocalJobService>(cfg.queue);
  } else {
    auto redis = rt::server::RedisJobService::create(cfg.redis_url, cfg.redis, cfg.queue, error);
    if (!redis) {
      std::cerr << "rt-server: " << error << "\n";
      return 1;
    }
    if (cfg.redis.worker_only) return run_worker(*redis, signals, *log);
    service = std::move(redis);
  }
  rt::api::JobService& jobs = *service;
  const rt::server::HttpServerOptions http = http_options(cfg);
  rt::server::HttpServer svr(http);
  cfg.api.extra_metrics = [&svr] { return rt::server::connection_metrics(svr.stats()); };
  set_limits(svr, cfg);
  rt::api::HttpApi api(svr, jobs, cfg.api);

  const int port = bind_port(svr, cfg);
  if (port <= 0) {
    std::cerr << "rt-server: cannot listen on " << cfg.host << ":" << cfg.port << "\n";
    return 1;
  }
  raise_listen_backlog(port, 4096);
  std::printf("listening on http://%s:%d\n", cfg.host.c_str(), port);
  std::fflush(stdout);
  log->write({{"event", "start"}, {"host", cfg.host}, {"port", port}, {"render_workers", cfg.queue.workers},
              {"render_threads", cfg.queue.render_threads}, {"http_threads", static_cast<int>(http.threads)},
              {"auth", cfg.api.token.empty() ? "none" : "bearer"}});

  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    if (sig != 0) drain_and_stop(sig, jobs, svr, cfg, *log);
  });

  svr.listen_after_bind();
  // listen_after_bind() returns only after stop(); if it failed by itself, wake the signal thread.
  if (signal_thread.joinable()) {
    pthread_kill(signal_thread.native_handle(), SIGTERM);
    signal_thread.join();
  }
  jobs.cancel_all_and_stop();
  log->write({{"event", "exit"}});
  return 0;
}
