#include "server/http/http_server.h"

#include "api/http/http_api.h"
#include "api/http/metric_text.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <functional>
#include <string>
#include <string_view>

namespace rt::server {

using Steady = std::chrono::steady_clock;

namespace {

constexpr std::size_t kRecvBuffer = 16 * 1024;
constexpr auto kSweepInterval = std::chrono::milliseconds(100);

// Waits until `fd` has one of `events` (or an error / hang-up, which the
// following recv/send reports) or the deadline passes.
bool wait_for(int fd, short events, Steady::time_point deadline) {
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Steady::now()).count();
    if (left < 0) return false;
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
    if (r > 0) return true;
    if (r < 0 && errno != EINTR) return false;
  }
}

std::chrono::microseconds timeout_of(time_t sec, time_t usec) {
  return std::chrono::seconds(sec) + std::chrono::microseconds(usec);
}

void address_of(const sockaddr_storage& a, std::string& ip, int& port) {
  char buf[INET6_ADDRSTRLEN] = {};
  if (a.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(a);
    inet_ntop(AF_INET, &v4.sin_addr, buf, sizeof buf);
    port = ntohs(v4.sin_port);
  } else if (a.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(a);
    inet_ntop(AF_INET6, &v6.sin6_addr, buf, sizeof buf);
    port = ntohs(v6.sin6_port);
  }
  ip = buf;
}

}  // namespace

struct HttpServer::Conn {
  socket_t sock = INVALID_SOCKET;
  std::unique_ptr<char[]> buf;  // received, not yet consumed: [begin, end); freed while idle
  std::size_t begin = 0, end = 0;
  std::size_t requests = 0;
  Steady::time_point idle_since;

  Conn() = default;
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;
  ~Conn() {
    if (sock != INVALID_SOCKET) {
      ::shutdown(sock, SHUT_RDWR);
      ::close(sock);
    }
  }
  [[nodiscard]] bool buffered() const { return begin < end; }
};

// One request's view of a connection. Bytes read past the request stay in
// the connection's buffer for the next (pipelined) request.
class HttpServer::ConnStream final : public httplib::Stream {
 public:
  ConnStream(Conn& c, std::chrono::microseconds read_timeout, std::chrono::microseconds write_timeout,
             std::size_t max_head, std::size_t max_body)
      : c_(c),
        read_timeout_(read_timeout),
        write_timeout_(write_timeout),
        head_deadline_(Steady::now() + read_timeout),
        max_head_(max_head),
        max_body_(max_body) {
    api::set_body_over_limit(false);
  }

  bool is_readable() const override {
    return c_.buffered() || wait_for(c_.sock, POLLIN, Steady::now() + read_timeout_);
  }

  bool is_writable() const override {
    pollfd p{c_.sock, POLLOUT, 0};
    const int ms = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(write_timeout_).count());
    if (::poll(&p, 1, ms) <= 0 || (p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) return false;
    // A peer that has closed its end reads nothing more: an event stream or a
    // download to it stops here rather than at the next failed write.
    char b;
    return ::recv(c_.sock, &b, 1, MSG_PEEK | MSG_DONTWAIT) != 0;
  }

  ssize_t read(char* ptr, size_t size) override {
    if (!in_head_ && framing_ == Framing::none) return 0;
    if (!c_.buffered()) {
      auto deadline = Steady::now() + read_timeout_;
      if (in_head_) deadline = std::min(deadline, head_deadline_);
      if (!wait_for(c_.sock, POLLIN, deadline)) return fail();
      if (!c_.buf) c_.buf = std::make_unique<char[]>(kRecvBuffer);
      ssize_t n;
      do {
        n = ::recv(c_.sock, c_.buf.get(), kRecvBuffer, 0);
      } while (n < 0 && errno == EINTR);
      if (n < 0) return fail();
      if (n == 0) return 0;
      c_.begin = 0;
      c_.end = static_cast<std::size_t>(n);
    }
    std::size_t n = std::min(size, c_.end - c_.begin);
    const char* src = c_.buf.get() + c_.begin;
    if (in_head_) {
      if (!scan_head(src, n)) return fail();
    } else if (framing_ == Framing::chunked) {
      // cpp-httplib 0.11 limits Content-Length bodies only; a chunked body is
      // cut here once its bytes on the wire pass the limit.
      if (body_bytes_ + n > max_body_) {
        api::set_body_over_limit(true);
        return fail();
      }
      body_bytes_ += n;
    }
    std::memcpy(ptr, src, n);
    c_.begin += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!wait_for(c_.sock, POLLOUT, Steady::now() + write_timeout_)) return -1;
    ssize_t n;
    do {
      n = ::send(c_.sock, ptr, size, MSG_NOSIGNAL);
    } while (n < 0 && errno == EINTR);
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (::getpeername(c_.sock, reinterpret_cast<sockaddr*>(&a), &len) == 0) address_of(a, ip, port);
  }

  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (::getsockname(c_.sock, reinterpret_cast<sockaddr*>(&a), &len) == 0) address_of(a, ip, port);
  }

  socket_t socket() const override { return c_.sock; }

  // The request could not be read whole (timeout, over a limit, error): what
  // follows on the connection is not a request boundary, so it is closed.
  [[nodiscard]] bool failed() const { return failed_; }

 private:
  // Follows the head to its blank line (CR LF CR LF); false once it is over the size limit.
  bool scan_head(const char* p, std::size_t n) {
    for (std::size_t i = 0; i < n && in_head_; ++i) {
      const char ch = p[i];
      if (head_.size() >= max_head_) return false;
      head_ += ch;
      if (ch == '\r') crlf_ = crlf_ == 2 ? 3 : 1;
      else if (ch == '\n') crlf_ = crlf_ == 1 ? 2 : crlf_ == 3 ? 4 : 0;
      else crlf_ = 0;
      if (crlf_ == 4) {
        in_head_ = false;
        framing_ = framing_of(head_);
        head_.clear();
        head_.shrink_to_fit();
        // What follows the head in this read is body.
        if (framing_ == Framing::chunked) body_bytes_ = n - i - 1;
      }
    }
    return true;
  }

  enum class Framing { none, length, chunked };

  ssize_t fail() {
    failed_ = true;
    return -1;
  }

  // RFC 9112 6.3: a request with neither Content-Length nor Transfer-Encoding
  // has no body. cpp-httplib 0.11 instead reads a POST without them until the
  // connection closes, so `curl -X POST` waited out the read timeout for a 400.
  static Framing framing_of(const std::string& head) {
    Framing f = Framing::none;
    for (std::size_t pos = head.find("\r\n"); pos != std::string::npos && pos + 2 < head.size();
         pos = head.find("\r\n", pos + 2)) {
      const std::size_t eol = head.find("\r\n", pos + 2);
      std::string line = head.substr(pos + 2, eol == std::string::npos ? std::string::npos : eol - pos - 2);
      for (char& ch : line) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (line.rfind("transfer-encoding:", 0) == 0) {
        // cpp-httplib reads a body as chunked when the header says "chunked".
        if (line.find("chunked") != std::string::npos) return Framing::chunked;
        f = Framing::length;
      } else if (line.rfind("content-length:", 0) == 0) {
        f = Framing::length;
      }
    }
    return f;
  }

  Conn& c_;
  std::chrono::microseconds read_timeout_, write_timeout_;
  Steady::time_point head_deadline_;  // the whole head must be in by then
  std::size_t max_head_;
  std::size_t max_body_;
  std::size_t body_bytes_ = 0;  // of a chunked body, on the wire
  std::string head_;  // the head so far (at most max_head_ bytes)
  bool in_head_ = true;
  Framing framing_ = Framing::none;
  bool failed_ = false;
  int crlf_ = 0;  // progress through CR LF CR LF
};

// cpp-httplib's task queue for this server: a fixed set of threads, counted
// for /metrics, that stops the idle set before it stops itself.
class HttpServer::Pool final : public httplib::TaskQueue {
 public:
  Pool(HttpServer& owner, std::size_t n) : owner_(owner) {
    for (std::size_t i = 0; i < std::max<std::size_t>(1, n); ++i) threads_.emplace_back([this] { run(); });
  }
  ~Pool() override = default;

  void enqueue(std::function<void()> fn) override {
    {
      std::lock_guard lock(mu_);
      jobs_.push_back(std::move(fn));
      ++owner_.queued_;
    }
    cv_.notify_one();
  }

  // cpp-httplib calls this once its accept loop has ended.
  void shutdown() override {
    owner_.stop_idle_set();
    {
      std::lock_guard lock(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
    std::lock_guard lock(owner_.mu_);
    owner_.pool_ = nullptr;
  }

 private:
  void run() {
    for (;;) {
      std::function<void()> fn;
      {
        std::unique_lock lock(mu_);
        cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
        if (jobs_.empty()) return;
        fn = std::move(jobs_.front());
        jobs_.pop_front();
        --owner_.queued_;
      }
      ++owner_.busy_;
      try {
        fn();
      } catch (...) {
        // Whatever escaped cpp-httplib (bad_alloc while reading a request)
        // costs that connection, which its Conn closes, not the pool thread.
      }
      --owner_.busy_;
    }
  }

  HttpServer& owner_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

std::size_t raise_open_files_limit() {
  rlimit r{};
  if (getrlimit(RLIMIT_NOFILE, &r) != 0) return 1024;
  if (r.rlim_cur < r.rlim_max) {
    rlimit want = r;
    want.rlim_cur = r.rlim_max == RLIM_INFINITY ? std::max<rlim_t>(r.rlim_cur, 65536) : r.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &want) == 0) r = want;
  }
  return r.rlim_cur == RLIM_INFINITY ? 65536 : static_cast<std::size_t>(r.rlim_cur);
}

std::string connection_metrics(const HttpServerStats& s) {
  std::string o;
  api::gauge(o, "rt_http_connections_idle", "Keep-alive connections waiting for their next request (no thread held).",
             s.idle);
  api::gauge(o, "rt_http_threads_busy", "HTTP pool threads reading or answering a request.", s.busy);
  api::gauge(o, "rt_http_connections_queued", "Connections with a request waiting for an HTTP thread.", s.queued);
  api::counter(o, "rt_http_idle_closed_total", "Idle connections closed by the keep-alive timeout or the idle cap.",
               s.idle_closed);
  return o;
}

HttpServer::HttpServer(HttpServerOptions options) : options_(options) {
  new_task_queue = [this] {
    auto* p = new Pool(*this, options_.threads);
    {
      std::lock_guard lock(mu_);
      pool_ = p;
    }
    start_idle_set();
    return p;
  };
}

HttpServer::~HttpServer() { stop_idle_set(); }

HttpServerStats HttpServer::stats() const {
  HttpServerStats s;
  s.busy = busy_;
  s.queued = queued_;
  std::lock_guard lock(mu_);
  s.idle = idle_.size();
  s.idle_closed = idle_closed_;
  return s;
}

bool HttpServer::process_and_close_socket(socket_t sock) {
  auto c = std::make_shared<Conn>();
  c->sock = sock;
  serve(std::move(c));
  return true;
}

void HttpServer::serve(std::shared_ptr<Conn> c) {
  const auto read_timeout = timeout_of(read_timeout_sec_, read_timeout_usec_);
  const auto write_timeout = timeout_of(write_timeout_sec_, write_timeout_usec_);
  for (;;) {
    if (svr_sock_ == INVALID_SOCKET) break;  // stopping: no further requests, as cpp-httplib does
    if (!c->buffered()) {
      pollfd p{c->sock, POLLIN, 0};
      const int r = ::poll(&p, 1, 0);
      if (r == 0) return park(std::move(c));
      if (r < 0 && errno != EINTR) break;
    }
    const bool last = ++c->requests >= keep_alive_max_count_;
    ConnStream strm(*c, read_timeout, write_timeout, options_.max_head_bytes, payload_max_length_);
    bool closed = false;
    if (!process_request(strm, last, closed, nullptr) || closed || last || strm.failed()) break;
  }
  close_conn(*c);
}

void HttpServer::close_conn(Conn& c) {
  if (c.sock == INVALID_SOCKET) return;
  ::shutdown(c.sock, SHUT_RDWR);
  ::close(c.sock);
  c.sock = INVALID_SOCKET;
}

void HttpServer::park(std::shared_ptr<Conn> c) {
  c->buf.reset();
  c->begin = c->end = 0;
  std::lock_guard lock(mu_);
  if (idle_stopping_ || epoll_fd_ < 0) return close_conn(*c);
  if (idle_.size() >= options_.max_idle) {
    auto oldest = std::min_element(idle_.begin(), idle_.end(), [](const auto& a, const auto& b) {
      return a.second->idle_since < b.second->idle_since;
    });
    epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, oldest->second->sock, nullptr);
    close_conn(*oldest->second);
    idle_.erase(oldest);
    ++idle_closed_;
  }
  c->idle_since = Steady::now();
  epoll_event ev{};
  ev.events = EPOLLIN | EPOLLRDHUP | EPOLLONESHOT;
  ev.data.ptr = c.get();
  if (epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, c->sock, &ev) != 0) return close_conn(*c);
  Conn* key = c.get();
  idle_.emplace(key, std::move(c));
}

void HttpServer::start_idle_set() {
  std::lock_guard lock(mu_);
  idle_stopping_ = false;
  epoll_fd_ = epoll_create1(EPOLL_CLOEXEC);
  idle_thread_ = std::thread([this] { idle_loop(); });
}

void HttpServer::stop_idle_set() {
  {
    std::lock_guard lock(mu_);
    idle_stopping_ = true;
  }
  if (idle_thread_.joinable()) idle_thread_.join();
  std::lock_guard lock(mu_);
  for (auto& [key, c] : idle_) close_conn(*c);
  idle_.clear();
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
  epoll_fd_ = -1;
}

// Hands connections whose next request has arrived (or that the client
// closed) back to the pool, and closes those idle past the keep-alive timeout.
void HttpServer::idle_loop() {
  std::array<epoll_event, 256> events{};
  auto next_sweep = Steady::now() + kSweepInterval;
  int ep = -1;
  {
    std::lock_guard lock(mu_);
    ep = epoll_fd_;
  }
  for (;;) {
    const int n = epoll_wait(ep, events.data(), static_cast<int>(events.size()), 50);
    std::vector<std::shared_ptr<Conn>> ready;
    {
      std::lock_guard lock(mu_);
      if (idle_stopping_) return;
      for (int i = 0; i < n; ++i) {
        const auto it = idle_.find(static_cast<Conn*>(events[static_cast<std::size_t>(i)].data.ptr));
        if (it == idle_.end()) continue;  // closed by max_idle meanwhile
        epoll_ctl(ep, EPOLL_CTL_DEL, it->second->sock, nullptr);
        ready.push_back(std::move(it->second));
        idle_.erase(it);
      }
      const auto now = Steady::now();
      if (now >= next_sweep) {
        next_sweep = now + kSweepInterval;
        const auto keep_alive = std::chrono::seconds(keep_alive_timeout_sec_);
        for (auto it = idle_.begin(); it != idle_.end();) {
          if (now - it->second->idle_since > keep_alive) {
            epoll_ctl(ep, EPOLL_CTL_DEL, it->second->sock, nullptr);
            close_conn(*it->second);
            it = idle_.erase(it);
            ++idle_closed_;
          } else {
            ++it;
          }
        }
      }
    }
    for (auto& c : ready) pool_->enqueue([this, c] { serve(c); });
  }
}

}  // namespace rt::server
