// libFuzzer target: raw bytes through the server's whole request path, in
// process and without sockets: cpp-httplib's request parsing, the pre-routing
// auth check, routing, every API handler over the real in-process job queue,
// the error handler and response writing. cpp-httplib 0.11's
// Server::process_request(Stream&, ...) is protected, so a subclass reaches it
// with an in-memory Stream.
//
// The first byte picks the server: even = open, odd = with a bearer token.
// "JOBID" in the input becomes the id of a job that has succeeded (so the
// image, compare, diff, events and delete routes are reached with a real id).
// Properties: no 500 (a handler threw or the queue failed a render), and every
// JSON or problem body is valid JSON (it echoes input bytes).

#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "api/http/http_api.h"
#include "fuzz_support.h"
#include "server/jobs/local_job_service.h"

namespace {

class FuzzServer final : public httplib::Server {
 public:
  using httplib::Server::process_request;
};

// Serves the input as the bytes a client sent; keeps what the server writes.
class MemoryStream final : public httplib::Stream {
 public:
  MemoryStream(std::string_view in, int fd) : in_(in), fd_(fd) {}

  bool is_readable() const override { return pos_ < in_.size(); }
  bool is_writable() const override { return out_.size() < kMaxOut; }
  ssize_t read(char* ptr, size_t size) override {
    const std::size_t n = std::min(size, in_.size() - pos_);
    std::copy_n(in_.data() + pos_, n, ptr);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    if (out_.size() + size > kMaxOut) return -1;  // a client that stopped reading
    out_.append(ptr, size);
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 40000;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 8080;
  }
  socket_t socket() const override { return fd_; }  // a live descriptor, should anything poll it

  [[nodiscard]] bool drained() const { return pos_ >= in_.size(); }
  [[nodiscard]] const std::string& output() const { return out_; }

 private:
  static constexpr std::size_t kMaxOut = 8u << 20;
  std::string_view in_;
  std::size_t pos_ = 0;
  std::string out_;
  int fd_;
};

struct Harness {
  Harness() {
    rt::server::LocalQueueConfig q;
    q.workers = 1;
    q.render_threads = 1;
    q.queue_capacity = 4;
    q.max_results = 16;
    q.max_jobs = 256;
    jobs = std::make_unique<rt::server::LocalJobService>(q);
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_STREAM, 0, sv) == 0) fd = sv[0];
    for (int i = 0; i < 2; ++i) {
      rt::api::ApiConfig c;
      c.limits = rt::fuzz::small_limits();
      c.max_body_bytes = 1 << 20;
      c.max_compare_pixels = 64 * 64;
      c.max_streams = 2;
      c.heartbeat = std::chrono::milliseconds(100);
      c.sync_timeout = std::chrono::milliseconds(150);
      c.max_sync_timeout = std::chrono::milliseconds(200);
      c.web_dir = std::string(RT_SOURCE_DIR) + "/server/web";
      c.examples_dir = std::string(RT_SOURCE_DIR) + "/server/examples";
      if (i == 1) c.token = "fuzz-token";
      servers[i] = std::make_unique<FuzzServer>();
      servers[i]->set_payload_max_length(c.max_body_bytes);
      apis[i] = std::make_unique<rt::api::HttpApi>(*servers[i], *jobs, c);
    }
  }

  // The id of a succeeded job, rendered again if an input deleted it.
  const std::string& known_job() {
    const auto s = job_id.empty() ? rt::api::JobLookup{} : jobs->status(job_id);
    if (s.lookup == rt::api::Lookup::found && s.status && s.status->state == rt::api::JobState::succeeded) return job_id;
    rt::api::SubmitRequest req;
    req.scene.width = 8;
    req.scene.height = 8;
    req.key = "fuzz-known-job-" + std::to_string(++generation);
    const auto r = jobs->submit(std::move(req));
    if (r.status) {
      job_id = r.status->id;
      for (int i = 0; i < 200; ++i) {
        const auto st = jobs->wait_for_change(job_id, 0, std::chrono::milliseconds(10));
        if (st.status && rt::api::is_terminal(st.status->state)) break;
      }
    }
    return job_id;
  }

  std::unique_ptr<rt::server::LocalJobService> jobs;
  std::unique_ptr<FuzzServer> servers[2];
  std::unique_ptr<rt::api::HttpApi> apis[2];
  std::string job_id;
  int generation = 0;
  int fd = -1;
};

// Checks what one process_request() call wrote: one response (after an
// interim "100 Continue"), or nothing.
void check_response(std::string_view out) {
  if (out.empty()) return;
  if (out.rfind("HTTP/1.1 100 Continue\r\n\r\n", 0) == 0) out.remove_prefix(25);
  const std::size_t head_end = out.find("\r\n\r\n");
  if (out.substr(0, 9) != "HTTP/1.1 " || head_end == std::string_view::npos) {
    rt::fuzz::property_failed("not an HTTP response", out.substr(0, 200));
  }
  std::string head(out.substr(0, head_end));
  for (char& c : head) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (head.substr(9, 3) == "500") rt::fuzz::property_failed("500 Internal Server Error", out.substr(0, 2000));
  const bool json_body = head.find("\r\ncontent-type: application/json") != std::string::npos ||
                         head.find("\r\ncontent-type: application/problem+json") != std::string::npos;
  const std::size_t cl = head.find("\r\ncontent-length: ");
  if (!json_body || cl == std::string::npos) return;
  const std::size_t len = std::stoul(head.substr(cl + 18));
  const std::string_view body = out.substr(head_end + 4);
  if (body.size() != len) return;  // a HEAD answer
  if (!nlohmann::json::accept(body)) rt::fuzz::property_failed("a JSON body that is not valid JSON", out.substr(0, 3000));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Harness* h = new Harness;  // lives for the process: its threads serve every input
  if (size == 0) return 0;
  FuzzServer& svr = *h->servers[data[0] & 1];
  std::string in(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (in.find("JOBID") != std::string::npos) {
    const std::string id = h->known_job();
    for (std::size_t p = in.find("JOBID"); p != std::string::npos; p = in.find("JOBID", p + id.size())) {
      in.replace(p, 5, id);
    }
  }
  MemoryStream strm(in, h->fd);
  // At most three requests of a keep-alive connection: each may wait for a render.
  for (int i = 0; i < 3 && !strm.drained(); ++i) {
    bool closed = false;
    const std::size_t before = strm.output().size();
    const bool ok = svr.process_request(strm, false, closed, nullptr);
    check_response(std::string_view(strm.output()).substr(before));
    if (!ok || closed) break;
  }
  return 0;
}
