// The hostile-input table of docs/RELIABILITY.md, against the real rt-server:
// each row asserts the exact 4xx, and then that the server still renders.

#include <algorithm>
#include <atomic>
#include <functional>
#include <thread>
#include <vector>

#include "core/image/image_io.h"
#include "raw_http.h"
#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Steady = std::chrono::steady_clock;

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;  // slower, and ASan's quarantine keeps freed memory resident
#else
constexpr bool kSanitized = false;
#endif
constexpr int kSlow = kSanitized ? 10 : 1;

// Every command of the text format that takes numbers.
const std::string kFullText =
    "DIMENSIONS 32 24\n"
    "BG_COLOR 0.1 0.2 0.3\n"
    "RAY_DEPTH 4\n"
    "AMBIENT_LIGHT 0.1 0.1 0.1\n"
    "CAMERA_POSITION 0 1 3\n"
    "CAMERA_RIGHT 1 0 0\n"
    "CAMERA_UP 0 1 0\n"
    "CAMERA_FORWARD 0 0 -1\n"
    "CAMERA_FOV_X 1.2\n"
    "NEW_LIGHT\n"
    "LIGHT_DIRECTION 0.3 1 0.5\n"
    "LIGHT_INTENSITY 1 1 1\n"
    "NEW_LIGHT\n"
    "LIGHT_POSITION 0 3 0\n"
    "LIGHT_INTENSITY 2 2 2\n"
    "LIGHT_ATTENUATION 1 0.1 0.01\n"
    "NEW_PRIMITIVE\n"
    "ELLIPSOID 1 1 1\n"
    "POSITION 0 1 -1\n"
    "ROTATION 0 0 0 1\n"
    "COLOR 1 0.5 0.25\n"
    "NEW_PRIMITIVE\n"
    "BOX 0.5 0.5 0.5\n"
    "POSITION 1.2 0.5 0\n"
    "DIELECTRIC\n"
    "IOR 1.5\n"
    "NEW_PRIMITIVE\n"
    "PLANE 0 1 0\n"
    "COLOR 0.3 0.3 0.3\n"
    "METALLIC\n";

// Every field of the JSON scene that holds a number.
json full_json() {
  return json::parse(R"({"width": 32, "height": 24, "background": [0.1, 0.2, 0.3], "integrator": "whitted",
    "ray_depth": 4, "ambient": [0.1, 0.1, 0.1],
    "camera": {"position": [0, 1, 3], "right": [1, 0, 0], "up": [0, 1, 0], "forward": [0, 0, -1], "fov_x": 1.2},
    "lights": [{"type": "directional", "direction": [0.3, 1, 0.5], "intensity": [1, 1, 1]},
               {"type": "point", "position": [0, 3, 0], "intensity": [2, 2, 2], "attenuation": [1, 0.1, 0.01]}],
    "objects": [{"type": "ellipsoid", "radii": [1, 1, 1], "position": [0, 1, -1], "rotation": [0, 0, 0, 1],
                 "color": [1, 0.5, 0.25], "material": "diffuse", "ior": 1.5},
                {"type": "box", "half_size": [0.5, 0.5, 0.5], "position": [1.2, 0.5, 0], "material": "dielectric", "ior": 1.5},
                {"type": "plane", "normal": [0, 1, 0], "color": [0.3, 0.3, 0.3], "material": "metallic"}]})");
}

const std::string kJsonHead =
    R"({"width": 8, "height": 8, "camera": {"position": [0, 0, 0], "right": [1, 0, 0], "up": [0, 1, 0],)"
    R"( "forward": [0, 0, -1], "fov_x": 1.5}, )";

void numeric_pointers(const json& j, const std::string& at, std::vector<std::string>& out) {
  if (j.is_number()) out.push_back(at);
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) numeric_pointers(v, at + "/" + k, out);
  }
  if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) numeric_pointers(j[i], at + "/" + std::to_string(i), out);
  }
}

class Hostile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    raise_open_files_limit();
    // A short read timeout for the slow clients; a body limit above 10^6
    // objects' worth, so that it is the object limit that refuses them.
    server_ = std::make_unique<ServerProcess>(
        std::vector<std::string>{"--read-timeout", "2", "--keep-alive", "60", "--max-body-bytes", "67108864",
                                 "--web-dir", RT_WEB_DIR, "--render-threads", "2"},
        "hostile_test");
  }
  static void TearDownTestSuite() { server_.reset(); }

  static ServerProcess& server() { return *server_; }
  static httplib::Client cli() { return server_->client(); }

  static httplib::Result post(const std::string& path, const std::string& body, const std::string& type) {
    auto c = cli();
    return c.Post(path.c_str(), body, type.c_str());
  }

  // The row's closing check: a normal scene still renders to a PNG.
  static void expect_still_renders(ServerProcess& s = *server_) {
    static std::atomic<int> tag{5000};
    auto c = s.client();
    auto r = c.Post("/v1/render", small_scene(24, 16, tag++, 3), "text/plain");
    ASSERT_TRUE(r) << "no answer to a normal render";
    ASSERT_EQ(r->status, 200) << r->body.substr(0, 300);
    EXPECT_EQ(r->body.substr(0, 4), "\x89PNG");
  }

  static std::string raw_exchange(const std::string& request, std::chrono::milliseconds wait = 10s) {
    RawConn conn(server_->port());
    conn.send(request);
    return conn.read_response(wait);
  }

  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> Hostile::server_;

TEST_F(Hostile, HugeDimensionsAre413) {
  expect_problem(post("/v1/jobs", "DIMENSIONS 100000 100000\n" + kFullText.substr(kFullText.find('\n') + 1), "text/plain"), 413);
  json j = full_json();
  j["width"] = 100000;
  j["height"] = 100000;
  auto r = post("/v1/jobs", j.dump(), "application/json");
  expect_problem(r, 413);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["path"], "/width");
  expect_still_renders();
}

TEST_F(Hostile, PixelsJustOverTheLimitAre413) {
  // The default limit is 4096 x 4096 pixels, each side at most 16384.
  for (const char* dims : {"DIMENSIONS 4097 4096\n", "DIMENSIONS 4096 4097\n", "DIMENSIONS 16384 1025\n", "DIMENSIONS 16385 1\n"}) {
    auto r = post("/v1/jobs", dims + kFullText.substr(kFullText.find('\n') + 1), "text/plain");
    expect_problem(r, 413);
    EXPECT_EQ(json::parse(r->body)["errors"][0]["line"], 1) << dims;
  }
  json j = full_json();
  j["width"] = 4097;
  j["height"] = 4096;
  expect_problem(post("/v1/jobs", j.dump(), "application/json"), 413);
  // At a small configured limit the boundary is exact: 100 x 100 renders, one pixel more does not.
  ServerProcess small({"--max-pixels", "10000"}, "hostile_pixels");
  auto c = small.client();
  auto at = c.Post("/v1/jobs", small_scene(100, 100, 1, 2), "text/plain");
  ASSERT_TRUE(at);
  EXPECT_EQ(at->status, 202) << at->body;
  expect_problem(c.Post("/v1/jobs", small_scene(101, 100, 1, 2), "text/plain"), 413);
  expect_problem(c.Post("/v1/jobs", small_scene(10001, 1, 1, 2), "text/plain"), 413);
  expect_still_renders(small);
  expect_still_renders();
}

TEST_F(Hostile, HugeRayDepthIs413) {
  for (const char* depth : {"1e9", "1000000000", "65"}) {
    std::string scene = kFullText;
    scene.replace(scene.find("RAY_DEPTH 4"), 11, std::string("RAY_DEPTH ") + depth);
    auto r = post("/v1/jobs", scene, "text/plain");
    expect_problem(r, 413);
    EXPECT_EQ(json::parse(r->body)["errors"][0]["line"], 3) << depth;
  }
  json j = full_json();
  j["ray_depth"] = 1e9;
  auto r = post("/v1/jobs", j.dump(), "application/json");
  expect_problem(r, 413);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["path"], "/ray_depth");
  expect_still_renders();
}

TEST_F(Hostile, NonFiniteNumbersInEveryTextFieldAre400NamingTheLine) {
  auto c = cli();
  ASSERT_EQ(c.Post("/v1/jobs", kFullText, "text/plain")->status, 202);  // the unmodified scene is fine
  int requests = 0;
  std::size_t pos = 0;
  for (int line = 1; pos < kFullText.size(); ++line) {
    const std::size_t end = kFullText.find('\n', pos);
    const std::string text = kFullText.substr(pos, end - pos);
    std::vector<std::size_t> arg_starts;
    for (std::size_t i = 1; i < text.size(); ++i) {
      if (text[i - 1] == ' ' && text[i] != ' ') arg_starts.push_back(i);
    }
    for (std::size_t a = 0; a < arg_starts.size(); ++a) {
      const std::size_t b = arg_starts[a];
      const std::size_t e = a + 1 < arg_starts.size() ? arg_starts[a + 1] - 1 : text.size();
      for (const char* bad : {"nan", "-nan", "NaN", "inf", "-inf", "infinity", "1e400", "-1e400", "1e39"}) {
        const std::string changed = text.substr(0, b) + bad + text.substr(e);
        const std::string scene = kFullText.substr(0, pos) + changed + kFullText.substr(end);
        auto r = c.Post("/v1/jobs", scene, "text/plain");
        ++requests;
        ASSERT_TRUE(r);
        ASSERT_EQ(r->status, 400) << changed << " -> " << r->body;
        EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
        const json j = json::parse(r->body);
        bool named = false;
        for (const auto& err : j["errors"]) named = named || err.value("line", 0) == line;
        EXPECT_TRUE(named) << changed << " -> " << r->body;
      }
    }
    pos = end + 1;
  }
  EXPECT_GT(requests, 300);
  expect_still_renders();
}

TEST_F(Hostile, NonFiniteNumbersInEveryJsonFieldAre400NamingThePointer) {
  const json doc = full_json();
  auto c = cli();
  ASSERT_EQ(c.Post("/v1/jobs", doc.dump(), "application/json")->status, 202);
  std::vector<std::string> pointers;
  numeric_pointers(doc, "", pointers);
  ASSERT_GT(pointers.size(), 50u);
  for (const auto& p : pointers) {
    // NaN and Infinity are not JSON at all; 1e400 is JSON no double holds; 1e39 no float.
    for (const char* bad : {"1e400", "-1e400", "1e39", "NaN", "Infinity", "-Infinity", "nan"}) {
      json changed = doc;
      changed[json::json_pointer(p)] = "@@BAD@@";
      std::string body = changed.dump();
      body.replace(body.find("\"@@BAD@@\""), 9, bad);
      auto r = c.Post("/v1/jobs", body, "application/json");
      ASSERT_TRUE(r);
      ASSERT_EQ(r->status, 400) << p << " = " << bad << " -> " << r->body;
      const json j = json::parse(r->body);
      if (std::string_view(bad).find_first_of("0123456789") != std::string_view::npos) {
        bool named = false;
        for (const auto& err : j["errors"]) named = named || err.value("path", "") == p;
        EXPECT_TRUE(named) << p << " = " << bad << " -> " << r->body;
      }
    }
  }
  expect_still_renders();
}

TEST_F(Hostile, MillionObjectsAreRefusedByTheObjectLimitQuickly) {
  const long hwm_before = proc_status_kb(server().pid(), "VmHWM");
  std::string text = "DIMENSIONS 8 8\n";
  text.reserve(25'000'000);
  for (int i = 0; i < 1'000'000; ++i) text += "NEW_PRIMITIVE\nBOX 1 1 1\n";
  auto t0 = Steady::now();
  auto r = post("/v1/jobs", text, "text/plain");
  const auto text_ms = std::chrono::duration_cast<std::chrono::milliseconds>(Steady::now() - t0).count();
  expect_problem(r, 413);
  const json tj = json::parse(r->body);
  EXPECT_EQ(tj["errors"][0]["line"], 2 + 2 * 100000) << r->body;  // the 100,001st NEW_PRIMITIVE
  EXPECT_LT(text_ms, 60000 * kSlow);  // a hang guard; the figure is printed below

  std::string js = kJsonHead + "\"objects\": [";
  js.reserve(40'000'000);
  for (int i = 0; i < 1'000'000; ++i) js += std::string(i ? "," : "") + R"({"type": "box", "half_size": [1, 1, 1]})";
  js += "]}";
  t0 = Steady::now();
  r = post("/v1/jobs", js, "application/json");
  const auto json_ms = std::chrono::duration_cast<std::chrono::milliseconds>(Steady::now() - t0).count();
  expect_problem(r, 413);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["path"], "/objects") << r->body;
  EXPECT_LT(json_ms, 60000 * kSlow);  // a hang guard

  // Nothing was built per object past the limit: the peak grew by about the
  // bodies themselves, not by the half gigabyte a DOM of 10^6 objects takes.
  const long grown_mb = (proc_status_kb(server().pid(), "VmHWM") - hwm_before) / 1024;
  std::printf("10^6 objects: text refused in %lld ms, JSON in %lld ms; peak RSS grew %ld MB\n",
              static_cast<long long>(text_ms), static_cast<long long>(json_ms), grown_mb);
  if (!kSanitized) {
    EXPECT_LT(grown_mb, 200);
  }
  expect_still_renders();
}

TEST_F(Hostile, JsonNestedTenToTheFiveDeepIs400) {
  const int n = 100000;
  const std::string arrays = kJsonHead + "\"objects\": " + std::string(n, '[') + std::string(n, ']') + "}";
  auto r = post("/v1/jobs", arrays, "application/json");
  expect_problem(r, 400);
  EXPECT_NE(json::parse(r->body)["detail"].get<std::string>().find("nested deeper"), std::string::npos);
  std::string objects;
  for (int i = 0; i < n; ++i) objects += "{\"a\":";
  objects += '1';
  objects.append(static_cast<std::size_t>(n), '}');
  expect_problem(post("/v1/jobs", objects, "application/json"), 400);
  expect_still_renders();
}

TEST_F(Hostile, HundredMegabyteBodyIs413) {
  const std::string big(100'000'000, ' ');
  expect_problem(post("/v1/jobs", big, "text/plain"), 413);
  // The same chunked, without a Content-Length (which cpp-httplib alone does
  // not limit): refused once past the limit, not read to the end.
  RawConn conn(server().port());
  conn.send("POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: text/plain\r\nTransfer-Encoding: chunked\r\n\r\n");
  const std::string chunk = "100000\r\n" + std::string(1 << 20, ' ') + "\r\n";
  std::size_t sent = 0;
  for (; sent < 100; ++sent) {
    pollfd p{conn.fd(), POLLIN, 0};
    if (::poll(&p, 1, 0) > 0 || !conn.send(chunk)) break;  // answered (or closed) early
  }
  const std::string resp = conn.read_response(20s);
  EXPECT_EQ(status_of(resp), 413) << resp.substr(0, 300);
  EXPECT_LT(sent, 100u) << "the whole 100 MB was read";
  expect_still_renders();
}

TEST_F(Hostile, TruncatedBodyIs400) {
  // A read timeout of 60 s: "at once" is then anything well under it, so a
  // slow machine passes and a server that waits out the timeout fails.
  ServerProcess patient({"--read-timeout", "60"}, "hostile_truncated");
  const std::string scene = small_scene(16, 16, 1);
  RawConn conn(patient.port());
  conn.send("POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: text/plain\r\nContent-Length: " +
            std::to_string(scene.size()) + "\r\n\r\n" + scene.substr(0, scene.size() / 2));
  conn.shutdown_write();
  const auto t0 = Steady::now();
  const std::string resp = conn.read_response(10s);
  EXPECT_EQ(status_of(resp), 400) << resp;
  EXPECT_LT(Steady::now() - t0, 30s);  // at once: the client said it was done
  expect_still_renders(patient);
}

TEST_F(Hostile, WrongContentLengthIs400Or413) {
  const std::string scene = small_scene(16, 16, 2);
  auto head = [](const std::string& cl) {
    return "POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: text/plain\r\nContent-Length: " + cl + "\r\n\r\n";
  };
  {
    // Longer than the body: the server waits out the read timeout (2 s), then answers 400.
    RawConn conn(server().port());
    conn.send(head(std::to_string(scene.size() + 100)) + scene);
    const auto t0 = Steady::now();
    const std::string resp = conn.read_response(20s);
    EXPECT_EQ(status_of(resp), 400) << resp;
    EXPECT_GE(Steady::now() - t0, 1500ms);
    EXPECT_LT(Steady::now() - t0, 30s);  // a hang guard
  }
  {
    // Shorter: the scene is cut ("DIMENSIONS" alone) and the rest is no request.
    RawConn conn(server().port());
    conn.send(head("10") + scene);
    const std::string first = conn.read_response(10s);
    EXPECT_EQ(status_of(first), 400) << first;
    EXPECT_EQ(json::parse(body_of(first))["type"], "/problems/invalid-scene");
    EXPECT_EQ(status_of(conn.read_response(10s)), 400);
  }
  // Not a number, negative, and beyond 64 bits.
  EXPECT_EQ(status_of(raw_exchange(head("abc") + scene)), 400);
  EXPECT_EQ(status_of(raw_exchange(head("-1") + scene)), 413);
  EXPECT_EQ(status_of(raw_exchange(head("99999999999999999999999") + scene)), 413);
  {
    // No Content-Length at all: no body (RFC 9112), answered at once rather
    // than after the read timeout (60 s here, so that a slow machine passes).
    ServerProcess patient({"--read-timeout", "60"}, "hostile_no_length");
    RawConn conn(patient.port());
    const auto t0 = Steady::now();
    conn.send("POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: text/plain\r\n\r\n");
    const std::string resp = conn.read_response(10s);
    EXPECT_EQ(status_of(resp), 400) << resp;
    EXPECT_LT(Steady::now() - t0, 30s);
  }
  expect_still_renders();
}

TEST_F(Hostile, SlowlorisIsTimedOutWhileOthersAreServed) {
  // The request line at once, then one header byte a second: the head must be
  // complete within the read timeout (2 s), however steadily bytes trickle in.
  RawConn slow(server().port());
  ASSERT_TRUE(slow.send("GET /healthz HTTP/1.1\r\n"));
  const std::string header = "X-Slow: " + std::string(60, 'a') + "\r\n";
  const auto t0 = Steady::now();
  std::string answer;
  bool closed = false;
  std::size_t sent = 0;
  int served = 0;
  long worst_ms = 0;
  for (; sent < header.size(); ++sent) {
    if (!slow.send(header.substr(sent, 1))) break;
    // Others are served meanwhile, at once.
    const auto a = Steady::now();
    auto c = cli();
    auto h = c.Get("/healthz");
    if (h && h->status == 200) ++served;
    worst_ms = std::max<long>(worst_ms, std::chrono::duration_cast<std::chrono::milliseconds>(Steady::now() - a).count());
    answer += slow.read_for(1000ms, &closed);
    if (closed || !answer.empty()) break;
  }
  const auto took = Steady::now() - t0;
  EXPECT_EQ(status_of(answer), 400) << answer;
  EXPECT_LE(sent, 5u) << "the slow head was allowed " << sent << " bytes";
  EXPECT_LT(took, 30s);  // a hang guard: `sent` is the bound that matters
  EXPECT_EQ(served, static_cast<int>(std::min(sent + 1, header.size())));
  // Starved, a /healthz would wait for the slow head's 2 s timeout.
  EXPECT_LT(worst_ms, 2000 * kSlow);
  expect_still_renders();
}

TEST_F(Hostile, ThousandIdleKeepAliveConnectionsDoNotStarveOthers) {
  // Half have been answered once and wait for their next request; half never said anything.
  std::vector<RawConn> idle;
  idle.reserve(1000);
  for (int i = 0; i < 1000; ++i) {
    idle.emplace_back(server().port());
    if (i % 2 == 0) idle.back().send("GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n");
  }
  const auto t0 = Steady::now();
  for (int i = 0; i < 1000; i += 2) ASSERT_EQ(status_of(idle[static_cast<std::size_t>(i)].read_response(30s)), 200) << i;
  const auto answered_ms = std::chrono::duration_cast<std::chrono::milliseconds>(Steady::now() - t0).count();

  // Everyone else is served as if they were not there.
  long worst_ms = 0;
  for (int i = 0; i < 20; ++i) {
    const auto a = Steady::now();
    auto c = cli();
    auto r = c.Get("/healthz");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    worst_ms = std::max<long>(worst_ms, std::chrono::duration_cast<std::chrono::milliseconds>(Steady::now() - a).count());
  }
  const auto a = Steady::now();
  expect_still_renders();
  const auto render_ms = std::chrono::duration_cast<std::chrono::milliseconds>(Steady::now() - a).count();
  auto c = cli();
  const std::string metrics = c.Get("/metrics")->body;
  const auto p = metrics.find("\nrt_http_connections_idle ");
  ASSERT_NE(p, std::string::npos);
  const int parked = std::stoi(metrics.substr(p + 26));
  std::printf("1000 idle connections: the 500 first requests answered in %lld ms; with all idle, worst /healthz %ld ms, "
              "a render %lld ms; %d connections parked\n",
              static_cast<long long>(answered_ms), worst_ms, static_cast<long long>(render_ms), parked);
  EXPECT_GE(parked, 990);
  // Hang guards (the figures are printed above): starved, a request would
  // wait on the idle connections' 60 s keep-alive.
  EXPECT_LT(answered_ms, 30000 * kSlow);
  EXPECT_LT(worst_ms, 30000 * kSlow);
  EXPECT_LT(render_ms, 30000 * kSlow);

  // The idle ones are still usable, and closing them frees them.
  ASSERT_TRUE(idle[0].send("GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n"));
  EXPECT_EQ(status_of(idle[0].read_response(10s)), 200);
  idle.clear();
  int left = -1;
  for (int i = 0; i < 100 && left != 0; ++i) {
    std::this_thread::sleep_for(50ms);
    const std::string m = c.Get("/metrics")->body;
    left = std::stoi(m.substr(m.find("\nrt_http_connections_idle ") + 26));
  }
  EXPECT_LE(left, 1);  // at most this client's own connection
}

TEST_F(Hostile, InvalidUtf8AnswersValidJson) {
  auto check = [](const httplib::Result& r, int status) {
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, status) << r->body;
    EXPECT_TRUE(valid_utf8(r->body)) << r->body;
    EXPECT_TRUE(json::accept(r->body)) << r->body;  // nlohmann refuses invalid UTF-8
  };
  auto c = cli();
  // Text: an unknown command (a warning, lenient; an error, strict) and a bad number.
  const std::string bad = "\xff\xfe\xc3(\xed\xa0\x80";
  check(c.Post("/v1/jobs", small_scene(8, 8, 3) + bad + " 1 2\n", "text/plain"), 202);
  auto strict = c.Post("/v1/jobs?strict=true", small_scene(8, 8, 3) + bad + " 1 2\n", "text/plain");
  check(strict, 400);
  EXPECT_NE(strict->body.find("\xef\xbf\xbd"), std::string::npos) << "bad bytes become U+FFFD";
  check(c.Post("/v1/jobs", "DIMENSIONS 8 " + bad + "\n", "text/plain"), 400);
  // JSON: in a string value and in a key (the parser's message quotes the bytes).
  json j = full_json();
  std::string body = j.dump();
  body.replace(body.find("\"whitted\""), 9, "\"whi" + bad + "tted\"");
  check(c.Post("/v1/jobs", body, "application/json"), 400);
  body = j.dump();
  body.replace(body.find("\"width\""), 7, "\"wid" + bad + "th\"");
  check(c.Post("/v1/jobs", body, "application/json"), 400);
  // In the path and in the Content-Type, both echoed in the detail.
  RawConn conn(server().port());
  conn.send("GET /v1/jobs/%ff%fe HTTP/1.1\r\nHost: t\r\n\r\n");
  const std::string resp = conn.read_response(10s);
  EXPECT_EQ(status_of(resp), 404);
  EXPECT_TRUE(valid_utf8(body_of(resp))) << resp;
  check(c.Post("/v1/jobs", small_scene(), ("text/" + bad).c_str()), 415);
  expect_still_renders();
}

TEST_F(Hostile, SceneOfOnlyUnknownCommandsIs400) {
  const std::string unknown = "FOO 1 2 3\nBAR\nBAZ baz\nSPHERE 1\nLOOK_AT 0 0 0\n";
  auto r = post("/v1/jobs", unknown, "text/plain");
  expect_problem(r, 400);
  const json j = json::parse(r->body);
  EXPECT_EQ(j["warnings"].size(), 5u) << r->body;  // each skipped line named
  EXPECT_NE(j["detail"].get<std::string>().find("DIMENSIONS"), std::string::npos);
  r = post("/v1/jobs?strict=true", unknown, "text/plain");
  expect_problem(r, 400);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["line"], 1);
  expect_problem(post("/v1/jobs", "", "text/plain"), 400);
  expect_problem(post("/v1/jobs", std::string("\x00\x01\x02\x03garbage\x7f", 12), "text/plain"), 400);
  expect_still_renders();
}

TEST_F(Hostile, PathTraversalIsRefused) {
  // Raw bytes on the wire, as no client library would normalise them.
  const std::vector<std::string> paths = {
      "/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2fetc%2fpasswd", "/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
      "/./../../etc/passwd", "//etc/passwd", "/\\..\\..\\etc\\passwd", "/%252e%252e/%252e%252e/etc/passwd",
      "/index.html/../../../etc/passwd", "/....//....//etc/passwd", "/%c0%ae%c0%ae/%c0%ae%c0%ae/etc/passwd",
      "/..", "/%2e%2e", "/v1/../../etc/passwd", "/v1/examples/..", "/v1/examples/%2e%2e",
      "/v1/examples/../../CMakeLists.txt", "/v1/examples/..%2f..%2fCMakeLists.txt",
      "/v1/examples/%2e%2e%2f%2e%2e%2fCMakeLists.txt", "/v1/examples/.hidden.txt",
      "/v1/examples/..%2f..%2f..%2f..%2fetc%2fpasswd", "/v1/examples/practice2.txt%2f..%2f..%2fREADME.md"};
  for (const auto& p : paths) {
    const std::string resp = raw_exchange("GET " + p + " HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(resp), 404) << p << "\n" << resp.substr(0, 200);
    EXPECT_EQ(resp.find("root:"), std::string::npos) << p;
    EXPECT_EQ(resp.find("cmake_minimum_required"), std::string::npos) << p;
  }
  // A NUL would cut the file name: index.html served as text/plain.
  for (const std::string p : {"/index.html%00.txt", "/v1/examples/practice2.txt%00.json"}) {
    const std::string resp = raw_exchange("GET " + p + " HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(resp), 400) << p << "\n" << resp.substr(0, 200);
  }
  EXPECT_EQ(status_of(raw_exchange("GET /index.html HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n")), 200);
  expect_still_renders();
}

// Image routes answer one byte range (206, or 416 past the end) as their
// Accept-Ranges: bytes promises; everything else ignores Range (found by
// tests/fuzz/http.cpp: cpp-httplib 0.11 cut every answer to the range,
// problem bodies included, and left explicit 200s without 206).
TEST_F(Hostile, ImagesAnswerOneByteRangeAndNothingElseIsCut) {
  auto c = cli();
  const httplib::Headers range{{"Range", "bytes=0-10"}};
  auto bad = c.Post("/v1/jobs", range, small_scene(), "application/xml");
  expect_problem(bad, 415);
  EXPECT_TRUE(bad->get_header_value("Content-Range").empty());
  auto r = c.Post("/v1/jobs", small_scene(16, 16, 90), "text/plain");
  const std::string id = json::parse(r->body)["id"];
  ASSERT_EQ(wait_terminal(c, id)["state"], "succeeded");
  auto status = c.Get(("/v1/jobs/" + id).c_str(), range);
  EXPECT_EQ(status->status, 200);
  EXPECT_TRUE(json::accept(status->body)) << status->body;
  for (const char* route : {"/image.png", "/image.pfm", "/thumb.png"}) {
    const std::string url = "/v1/jobs/" + id + route;
    auto full = c.Get(url.c_str());
    ASSERT_EQ(full->status, 200) << route;
    EXPECT_EQ(full->get_header_value("Accept-Ranges"), "bytes") << route;
    const std::string& b = full->body;
    const std::string n = std::to_string(b.size());
    const struct {
      const char* spec;
      int status;
      std::string body, content_range;
    } cases[] = {
        {"bytes=0-10", 206, b.substr(0, 11), "bytes 0-10/" + n},
        {"bytes=5-", 206, b.substr(5), "bytes 5-" + std::to_string(b.size() - 1) + "/" + n},
        {"bytes=-3", 206, b.substr(b.size() - 3), "bytes " + std::to_string(b.size() - 3) + "-" +
                                                      std::to_string(b.size() - 1) + "/" + n},
        {"bytes=0-99999999", 206, b, "bytes 0-" + std::to_string(b.size() - 1) + "/" + n},
        {"bytes=0-1,4-5", 200, b, ""},  // several ranges: the whole image (RFC 9110 allows it)
    };
    for (const auto& k : cases) {
      auto part = c.Get(url.c_str(), httplib::Headers{{"Range", k.spec}});
      ASSERT_TRUE(part) << k.spec;
      EXPECT_EQ(part->status, k.status) << route << " " << k.spec;
      EXPECT_TRUE(part->body == k.body) << route << " " << k.spec << ": " << part->body.size() << " bytes, expected "
                                        << k.body.size();
      EXPECT_EQ(part->get_header_value("Content-Range"), k.content_range) << route << " " << k.spec;
    }
    // A Range cpp-httplib cannot parse it refuses with 416 before routing (a
    // problem body, never a cut one).
    for (const char* malformed : {"bytes=7-3", "items=0-3"}) {
      expect_problem(c.Get(url.c_str(), httplib::Headers{{"Range", malformed}}), 416);
    }
    auto past = c.Get(url.c_str(), httplib::Headers{{"Range", "bytes=" + n + "-"}});
    expect_problem(past, 416);
    EXPECT_EQ(past->get_header_value("Content-Range"), "bytes */" + n);
    EXPECT_EQ(json::parse(past->body)["status"], 416);
    // If-Range with another version's ETag: the whole current image.
    auto other = c.Get(url.c_str(), httplib::Headers{{"Range", "bytes=0-3"}, {"If-Range", "\"elsewhere\""}});
    EXPECT_EQ(other->status, 200);
    EXPECT_TRUE(other->body == b);
    auto same = c.Get(url.c_str(), httplib::Headers{{"Range", "bytes=0-3"}, {"If-Range", full->get_header_value("ETag")}});
    EXPECT_EQ(same->status, 206);
    EXPECT_TRUE(same->body == b.substr(0, 4));
  }
  expect_still_renders();
}

TEST_F(Hostile, MissingOrWrongBearerTokenIs401AndRendersNothing) {
  ServerProcess locked({"--token", "s3cret-t0ken"}, "hostile_auth");
  auto c = locked.client();
  const std::string scene = small_scene(8, 8, 77);
  const std::vector<std::optional<std::string>> wrong = {
      std::nullopt, "", "Bearer", "Bearer ", "Bearer wrong", "Bearer s3cret-t0ke", "Bearer s3cret-t0kenX",
      "Bearer  s3cret-t0ken", "Basic czNjcmV0LXQwa2Vu", "s3cret-t0ken", "Bearer S3CRET-T0KEN", "Token s3cret-t0ken"};
  for (const auto& auth : wrong) {
    httplib::Headers h;
    if (auth) h.emplace("Authorization", *auth);
    const std::string what = auth ? "'" + *auth + "'" : "no header";
    const std::vector<std::function<httplib::Result()>> calls = {
        [&] { return c.Post("/v1/jobs", h, scene, "text/plain"); },
        [&] { return c.Post("/v1/render", h, scene, "text/plain"); },
        [&] { return c.Get("/v1/jobs", h); },
        [&] { return c.Get("/v1/jobs/j000001abcdef/image.png", h); },
        [&] { return c.Post("/v1/jobs/j000001abcdef/compare", h, "x", "image/png"); },
        [&] { return c.Delete("/v1/jobs/j000001abcdef", h); },
        [&] { return c.Get("/v1/examples", h); }};
    for (const auto& call : calls) {
      auto r = call();
      ASSERT_TRUE(r) << what;
      expect_problem(r, 401);
      EXPECT_FALSE(r->get_header_value("WWW-Authenticate").empty()) << what;
    }
  }
  // Nothing was queued or rendered.
  const std::string m = c.Get("/metrics")->body;
  for (const char* series : {"\nrt_renders_total 0\n", "\nrt_jobs_accepted_total 0\n", "\nrt_rays_traced_total 0\n",
                             "\nrt_jobs{state=\"queued\"} 0\n", "\nrt_jobs{state=\"succeeded\"} 0\n"}) {
    EXPECT_NE(m.find(series), std::string::npos) << series;
  }
  // The scheme is case-insensitive, the token is not.
  auto ok = c.Post("/v1/render", httplib::Headers{{"Authorization", "bearer s3cret-t0ken"}}, scene, "text/plain");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200) << ok->body;
}

TEST_F(Hostile, OversizedReferenceImageIs413) {
  auto c = cli();
  auto r = c.Post("/v1/jobs", small_scene(16, 16, 88), "text/plain");
  ASSERT_EQ(r->status, 202);
  const std::string id = json::parse(r->body)["id"];
  ASSERT_EQ(wait_terminal(c, id)["state"], "succeeded");
  const std::string compare = "/v1/jobs/" + id + "/compare";
  // Headers that claim 100000 x 100000 pixels, with hardly any data behind them.
  std::string png = rt::encode_png(Image8{16, 16, std::vector<std::uint8_t>(16 * 16 * 3, 7)});
  for (int i = 0; i < 4; ++i) {
    png[16 + i] = static_cast<char>((100000 >> (24 - 8 * i)) & 0xff);
    png[20 + i] = static_cast<char>((100000 >> (24 - 8 * i)) & 0xff);
  }
  expect_problem(c.Post(compare.c_str(), png, "image/png"), 413);
  expect_problem(c.Post(compare.c_str(), "P6\n100000 100000\n255\n" + std::string(1000, 'x'), "image/x-portable-pixmap"), 413);
  // A body over the body limit is refused before it is decoded.
  expect_problem(c.Post(compare.c_str(), std::string(70'000'000, 'P'), "image/png"), 413);
  // At a configured limit the boundary is exact: 16 x 16 = 256 pixels is one over 255.
  ServerProcess small({"--max-compare-pixels", "255"}, "hostile_compare");
  auto s = small.client();
  auto job = s.Post("/v1/jobs", small_scene(16, 16, 89), "text/plain");
  const std::string sid = json::parse(job->body)["id"];
  ASSERT_EQ(wait_terminal(s, sid)["state"], "succeeded");
  const std::string ref16 = rt::encode_png(Image8{16, 16, std::vector<std::uint8_t>(16 * 16 * 3, 7)});
  const std::string ref15 = rt::encode_png(Image8{16, 15, std::vector<std::uint8_t>(16 * 15 * 3, 7)});
  expect_problem(s.Post(("/v1/jobs/" + sid + "/compare").c_str(), ref16, "image/png"), 413);
  expect_problem(s.Post(("/v1/jobs/" + sid + "/compare").c_str(), ref15, "image/png"), 422);  // under it: read, wrong size
  expect_still_renders(small);
  expect_still_renders();
}

}  // namespace
}  // namespace rt::test
