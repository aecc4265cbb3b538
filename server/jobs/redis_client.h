#pragma once
// One hiredis connection with RAII, timeouts and reconnection, and a small
// pool of them for threads that share a Redis server.
//
// Nothing here throws: a transport failure (refused, reset, timed out) comes
// back as a reply of type io_error, and the next call reconnects (no sooner
// than a short backoff after the last failed attempt, so a dead server costs
// a failed call, not a connect storm). Commands are never retried here: many
// of ours (XADD, HINCRBY, EVAL) are not idempotent, so the caller decides.

#include <chrono>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

struct redisContext;

namespace rt::server {

struct RedisEndpoint {
  std::string host = "127.0.0.1";
  int port = 6379;
  int db = 0;
  std::string password;  // AUTH when not empty
  [[nodiscard]] std::string url() const;  // without the password
};

// redis://[[user]:password@]host[:port][/db]; nullopt with `error` set.
[[nodiscard]] std::optional<RedisEndpoint> parse_redis_url(std::string_view url, std::string& error);

struct RedisReply {
  enum class Type : std::uint8_t { io_error, nil, status, error, integer, string, array };
  Type type = Type::io_error;
  std::string str;         // string and status payloads; the message of error and io_error
  long long integer = 0;
  std::vector<RedisReply> elements;

  [[nodiscard]] bool io_failed() const { return type == Type::io_error; }
  [[nodiscard]] bool is_error() const { return type == Type::error || type == Type::io_error; }
  [[nodiscard]] bool is_nil() const { return type == Type::nil; }
  [[nodiscard]] bool is_array() const { return type == Type::array; }
  // Element i of an array reply; a nil reply past the end or for a non-array.
  [[nodiscard]] const RedisReply& at(std::size_t i) const;
  [[nodiscard]] std::size_t size() const { return elements.size(); }
  // An integer reply, or a string / status that holds a decimal integer.
  [[nodiscard]] std::optional<long long> as_int() const;
  // The string or status payload; "" for anything else.
  [[nodiscard]] const std::string& text() const;
};

class RedisClient {
 public:
  // `timeout` bounds connecting and each socket read or write; a blocking
  // command (XREADGROUP BLOCK) must block for less than it.
  RedisClient(RedisEndpoint endpoint, std::chrono::milliseconds timeout);
  ~RedisClient();
  RedisClient(const RedisClient&) = delete;
  RedisClient& operator=(const RedisClient&) = delete;

  RedisReply command(std::initializer_list<std::string_view> args);
  RedisReply command(const std::vector<std::string>& args);
  // Sends all commands before reading any reply: one round trip. One reply
  // per command, in order; after a transport failure the rest are io_error.
  std::vector<RedisReply> pipeline(const std::vector<std::vector<std::string>>& commands);

  // Connects now if not connected (respecting the backoff); true when connected.
  bool ensure_connected();
  [[nodiscard]] const std::string& last_error() const { return last_error_; }
  [[nodiscard]] const RedisEndpoint& endpoint() const { return endpoint_; }
  // Counts successful (re)connections; a change tells a caller that
  // per-connection state (e.g. a consumer group it created) may be gone.
  [[nodiscard]] std::uint64_t connections() const { return connections_; }

 private:
  RedisReply run(int argc, const char** argv, const std::size_t* lens);
  void drop(const std::string& why);

  RedisEndpoint endpoint_;
  std::chrono::milliseconds timeout_;
  redisContext* ctx_ = nullptr;
  std::string last_error_;
  std::chrono::steady_clock::time_point next_attempt_{};
  std::chrono::milliseconds backoff_{0};
  std::uint64_t connections_ = 0;
};

// Idle connections for threads that come and go (HTTP handlers): acquire()
// hands one out (a new one when none is idle); the handle gives it back.
class RedisPool {
 public:
  RedisPool(RedisEndpoint endpoint, std::chrono::milliseconds timeout, std::size_t max_idle = 8);

  class Handle {
   public:
    Handle(RedisPool* pool, std::unique_ptr<RedisClient> client) : pool_(pool), client_(std::move(client)) {}
    ~Handle();
    Handle(Handle&&) = default;
    Handle& operator=(Handle&&) = delete;
    RedisClient& operator*() const { return *client_; }
    RedisClient* operator->() const { return client_.get(); }

   private:
    RedisPool* pool_;
    std::unique_ptr<RedisClient> client_;
  };

  [[nodiscard]] Handle acquire();
  [[nodiscard]] const RedisEndpoint& endpoint() const { return endpoint_; }

 private:
  void give_back(std::unique_ptr<RedisClient> client);

  RedisEndpoint endpoint_;
  std::chrono::milliseconds timeout_;
  std::size_t max_idle_;
  std::mutex mu_;
  std::vector<std::unique_ptr<RedisClient>> idle_;
};

}  // namespace rt::server
