#pragma once
// rt-server's HTTP server: cpp-httplib's request parsing, routing and
// handlers, with connection handling of its own.
//
// cpp-httplib 0.11 keeps a pool thread on every keep-alive connection while
// it waits for the connection's next request, so as many idle connections as
// there are pool threads starve everyone else (1,000 idle browsers or load
// balancer connections would stall the service for minutes). Here a
// connection holds a pool thread only while a request is read and answered;
// between requests it waits in one epoll set, costing a descriptor and no
// thread. The head of a request (request line and headers) must also arrive
// whole within the read timeout and is bounded in size: cpp-httplib's timeout
// is per recv() only, so a client sending one byte a second (slowloris) would
// otherwise hold a thread for hours, and it accepts any number of headers.

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

namespace rt::server {

struct HttpServerOptions {
  std::size_t threads = 24;                 // requests read or answered at once
  std::size_t max_idle = 4096;              // idle keep-alive connections kept; past it the oldest is closed
  std::size_t max_head_bytes = 64 * 1024;   // request line and headers of one request
};

struct HttpServerStats {
  std::size_t idle = 0;       // keep-alive connections waiting for their next request
  std::size_t busy = 0;       // pool threads serving a connection
  std::size_t queued = 0;     // connections with a request waiting for a pool thread
  std::uint64_t idle_closed = 0;  // idle connections closed by the keep-alive timeout or max_idle
};

// Raises this process's soft limit of open files to the hard limit (idle
// connections are descriptors); returns the limit now in force.
std::size_t raise_open_files_limit();

// The server's connection figures in Prometheus text format, for /metrics.
[[nodiscard]] std::string connection_metrics(const HttpServerStats& s);

class HttpServer final : public httplib::Server {
 public:
  explicit HttpServer(HttpServerOptions options);
  ~HttpServer() override;
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  [[nodiscard]] HttpServerStats stats() const;

 private:
  struct Conn;
  class Pool;
  class ConnStream;

  // Called by cpp-httplib's accept loop (on a pool thread) for every new connection.
  bool process_and_close_socket(socket_t sock) override;

  void serve(std::shared_ptr<Conn> c);
  void park(std::shared_ptr<Conn> c);
  void close_conn(Conn& c);
  void start_idle_set();
  void stop_idle_set();
  void idle_loop();

  HttpServerOptions options_;
  Pool* pool_ = nullptr;  // owned by cpp-httplib's listen loop
  std::atomic<std::size_t> busy_{0}, queued_{0};

  mutable std::mutex mu_;
  int epoll_fd_ = -1;
  bool idle_stopping_ = false;
  std::unordered_map<Conn*, std::shared_ptr<Conn>> idle_;
  std::uint64_t idle_closed_ = 0;
  std::thread idle_thread_;
};

}  // namespace rt::server
