#include "server/jobs/redis_client.h"

#include <hiredis/hiredis.h>
#include <sys/time.h>

#include <algorithm>
#include <charconv>

namespace rt::server {

namespace {

using Steady = std::chrono::steady_clock;

constexpr std::chrono::milliseconds kMinBackoff{50};
constexpr std::chrono::milliseconds kMaxBackoff{1000};

RedisReply convert(const redisReply* r) {
  RedisReply out;
  if (r == nullptr) return out;
  switch (r->type) {
    case REDIS_REPLY_STRING:
      out.type = RedisReply::Type::string;
      out.str.assign(r->str, r->len);
      break;
    case REDIS_REPLY_STATUS:
      out.type = RedisReply::Type::status;
      out.str.assign(r->str, r->len);
      break;
    case REDIS_REPLY_ERROR:
      out.type = RedisReply::Type::error;
      out.str.assign(r->str, r->len);
      break;
    case REDIS_REPLY_INTEGER:
      out.type = RedisReply::Type::integer;
      out.integer = r->integer;
      break;
    case REDIS_REPLY_ARRAY:
      out.type = RedisReply::Type::array;
      out.elements.reserve(r->elements);
      for (std::size_t i = 0; i < r->elements; ++i) out.elements.push_back(convert(r->element[i]));
      break;
    default:
      out.type = RedisReply::Type::nil;
      break;
  }
  return out;
}

RedisReply io_error(std::string why) {
  RedisReply r;
  r.type = RedisReply::Type::io_error;
  r.str = std::move(why);
  return r;
}

timeval to_timeval(std::chrono::milliseconds ms) {
  timeval tv{};
  tv.tv_sec = static_cast<decltype(tv.tv_sec)>(ms.count() / 1000);
  tv.tv_usec = static_cast<decltype(tv.tv_usec)>((ms.count() % 1000) * 1000);
  return tv;
}

}  // namespace

std::string RedisEndpoint::url() const {
  std::string u = "redis://";
  u += host;
  u += ':';
  u += std::to_string(port);
  if (db != 0) {
    u += '/';
    u += std::to_string(db);
  }
  return u;
}

std::optional<RedisEndpoint> parse_redis_url(std::string_view url, std::string& error) {
  constexpr std::string_view scheme = "redis://";
  if (url.substr(0, scheme.size()) != scheme) {
    error = "the Redis URL must start with redis:// (got '" + std::string(url) + "')";
    return std::nullopt;
  }
  std::string_view rest = url.substr(scheme.size());
  RedisEndpoint ep;
  if (const auto at = rest.rfind('@'); at != std::string_view::npos) {
    std::string_view auth = rest.substr(0, at);
    if (const auto colon = auth.find(':'); colon != std::string_view::npos) auth = auth.substr(colon + 1);
    ep.password = std::string(auth);
    rest = rest.substr(at + 1);
  }
  if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
    const std::string_view db = rest.substr(slash + 1);
    if (!db.empty()) {
      const auto [p, ec] = std::from_chars(db.data(), db.data() + db.size(), ep.db);
      if (ec != std::errc() || p != db.data() + db.size() || ep.db < 0) {
        error = "bad database number in the Redis URL: '" + std::string(db) + "'";
        return std::nullopt;
      }
    }
    rest = rest.substr(0, slash);
  }
  if (const auto colon = rest.rfind(':'); colon != std::string_view::npos) {
    const std::string_view port = rest.substr(colon + 1);
    const auto [p, ec] = std::from_chars(port.data(), port.data() + port.size(), ep.port);
    if (ec != std::errc() || p != port.data() + port.size() || ep.port < 1 || ep.port > 65535) {
      error = "bad port in the Redis URL: '" + std::string(port) + "'";
      return std::nullopt;
    }
    rest = rest.substr(0, colon);
  }
  if (!rest.empty()) ep.host = std::string(rest);
  return ep;
}

const RedisReply& RedisReply::at(std::size_t i) const {
  static const RedisReply kNil = [] {
    RedisReply r;
    r.type = Type::nil;
    return r;
  }();
  return i < elements.size() ? elements[i] : kNil;
}

std::optional<long long> RedisReply::as_int() const {
  if (type == Type::integer) return integer;
  if (type != Type::string && type != Type::status) return std::nullopt;
  long long v = 0;
  const auto [p, ec] = std::from_chars(str.data(), str.data() + str.size(), v);
  if (ec != std::errc() || p != str.data() + str.size()) return std::nullopt;
  return v;
}

const std::string& RedisReply::text() const {
  static const std::string kEmpty;
  return type == Type::string || type == Type::status ? str : kEmpty;
}

RedisClient::RedisClient(RedisEndpoint endpoint, std::chrono::milliseconds timeout)
    : endpoint_(std::move(endpoint)), timeout_(timeout) {}

RedisClient::~RedisClient() {
  if (ctx_ != nullptr) redisFree(ctx_);
}

void RedisClient::drop(const std::string& why) {
  last_error_ = why;
  if (ctx_ != nullptr) {
    redisFree(ctx_);
    ctx_ = nullptr;
  }
}

bool RedisClient::ensure_connected() {
  if (ctx_ != nullptr) return true;
  const auto now = Steady::now();
  if (now < next_attempt_) return false;
  redisContext* c = redisConnectWithTimeout(endpoint_.host.c_str(), endpoint_.port, to_timeval(timeout_));
  auto fail = [&](const std::string& why) {
    if (c != nullptr) redisFree(c);
    last_error_ = why;
    backoff_ = std::clamp(backoff_ * 2, kMinBackoff, kMaxBackoff);
    next_attempt_ = now + backoff_;
    return false;
  };
  if (c == nullptr) return fail("cannot allocate a Redis context");
  if (c->err != 0) return fail(std::string("cannot connect to ") + endpoint_.url() + ": " + c->errstr);
  redisSetTimeout(c, to_timeval(timeout_));
  redisEnableKeepAlive(c);
  auto setup = [&](std::vector<const char*> argv) -> std::string {
    std::vector<std::size_t> lens;
    for (const char* a : argv) lens.push_back(std::char_traits<char>::length(a));
    auto* r = static_cast<redisReply*>(redisCommandArgv(c, static_cast<int>(argv.size()), argv.data(), lens.data()));
    if (r == nullptr) return std::string("connection lost during setup: ") + c->errstr;
    std::string err = r->type == REDIS_REPLY_ERROR ? std::string(r->str, r->len) : std::string();
    freeReplyObject(r);
    return err;
  };
  if (!endpoint_.password.empty()) {
    if (auto e = setup({"AUTH", endpoint_.password.c_str()}); !e.empty()) return fail("Redis AUTH failed: " + e);
  }
  if (endpoint_.db != 0) {
    const std::string db = std::to_string(endpoint_.db);
    if (auto e = setup({"SELECT", db.c_str()}); !e.empty()) return fail("Redis SELECT failed: " + e);
  }
  ctx_ = c;
  backoff_ = std::chrono::milliseconds(0);
  ++connections_;
  return true;
}

RedisReply RedisClient::run(int argc, const char** argv, const std::size_t* lens) {
  if (!ensure_connected()) return io_error(last_error_);
  auto* r = static_cast<redisReply*>(redisCommandArgv(ctx_, argc, argv, lens));
  if (r == nullptr) {
    const std::string why = std::string("Redis at ") + endpoint_.url() + ": " + (ctx_->errstr[0] ? ctx_->errstr : "connection lost");
    drop(why);
    return io_error(why);
  }
  RedisReply out = convert(r);
  freeReplyObject(r);
  return out;
}

namespace {

// hiredis takes a command as parallel arrays of pointers and lengths.
struct ArgArrays {
  std::vector<const char*> argv;
  std::vector<std::size_t> lens;

  template <typename Range>
  explicit ArgArrays(const Range& args) {
    argv.reserve(args.size());
    lens.reserve(args.size());
    for (const auto& a : args) {
      argv.push_back(a.data());
      lens.push_back(a.size());
    }
  }
};

}  // namespace

RedisReply RedisClient::command(std::initializer_list<std::string_view> args) {
  ArgArrays a(args);
  return run(static_cast<int>(a.argv.size()), a.argv.data(), a.lens.data());
}

RedisReply RedisClient::command(const std::vector<std::string>& args) {
  ArgArrays a(args);
  return run(static_cast<int>(a.argv.size()), a.argv.data(), a.lens.data());
}

std::vector<RedisReply> RedisClient::pipeline(const std::vector<std::vector<std::string>>& commands) {
  std::vector<RedisReply> out;
  out.reserve(commands.size());
  if (commands.empty()) return out;
  if (!ensure_connected()) {
    for (std::size_t i = 0; i < commands.size(); ++i) out.push_back(io_error(last_error_));
    return out;
  }
  std::vector<const char*> argv;
  std::vector<std::size_t> lens;
  for (const auto& cmd : commands) {
    argv.clear();
    lens.clear();
    for (const auto& a : cmd) {
      argv.push_back(a.data());
      lens.push_back(a.size());
    }
    if (redisAppendCommandArgv(ctx_, static_cast<int>(argv.size()), argv.data(), lens.data()) != REDIS_OK) {
      const std::string why = std::string("Redis at ") + endpoint_.url() + ": cannot queue a command";
      drop(why);
      for (std::size_t i = 0; i < commands.size(); ++i) out.push_back(io_error(why));
      return out;
    }
  }
  for (std::size_t i = 0; i < commands.size(); ++i) {
    void* raw = nullptr;
    if (ctx_ == nullptr || redisGetReply(ctx_, &raw) != REDIS_OK || raw == nullptr) {
      const std::string why = std::string("Redis at ") + endpoint_.url() + ": " +
                              (ctx_ != nullptr && ctx_->errstr[0] ? ctx_->errstr : "connection lost");
      drop(why);
      while (out.size() < commands.size()) out.push_back(io_error(why));
      return out;
    }
    out.push_back(convert(static_cast<redisReply*>(raw)));
    freeReplyObject(raw);
  }
  return out;
}

RedisPool::RedisPool(RedisEndpoint endpoint, std::chrono::milliseconds timeout, std::size_t max_idle)
    : endpoint_(std::move(endpoint)), timeout_(timeout), max_idle_(max_idle) {}

RedisPool::Handle::~Handle() {
  if (pool_ != nullptr && client_) pool_->give_back(std::move(client_));
}

RedisPool::Handle RedisPool::acquire() {
  {
    std::lock_guard lock(mu_);
    if (!idle_.empty()) {
      auto c = std::move(idle_.back());
      idle_.pop_back();
      return Handle(this, std::move(c));
    }
  }
  return Handle(this, std::make_unique<RedisClient>(endpoint_, timeout_));
}

void RedisPool::give_back(std::unique_ptr<RedisClient> client) {
  std::lock_guard lock(mu_);
  if (idle_.size() < max_idle_) idle_.push_back(std::move(client));
}

}  // namespace rt::server
