// RedisJobService, the workers: threads that take tiles off the stream, render them and hand them back.
// (The class is split by role across server/jobs/redis_*.cpp: see redis_job_internal.h.)
#include "server/jobs/redis_job_service.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "api/codecs/scene_json.h"
#include "core/image/image_io.h"
#include "core/render/pixel_variance.h"
#include "server/jobs/redis_job_internal.h"
#include "server/jobs/redis_lua.h"

namespace rt::server {

using namespace redis_internal;

// ---- tile workers -----------------------------------------------------------

std::shared_ptr<RedisJobService::RenderContext> RedisJobService::context(RedisClient& c, const std::string& rid) {
  {
    std::lock_guard lock(ctx_mu_);
    for (const auto& x : contexts_) {
      if (x->rid == rid) return x;
    }
  }
  const RedisReply r = c.command({"HMGET", k("render:" + rid), "scene", "dlc", "width", "height", "tw", "th", "cols", "rows"});
  if (r.is_error() || r.at(0).is_nil()) return nullptr;  // over (the scene is dropped then) or gone
  auto ctx = std::make_shared<RenderContext>();
  ctx->rid = rid;
  api::SceneDecode d = api::decode_json_scene(r.at(0).str, trusted_decode());
  if (!d.ok()) {
    fail_render(c, rid, "a worker could not decode the render's scene: " +
                            (d.errors.empty() ? std::string("unknown error") : api::describe(d.errors.front())));
    return nullptr;
  }
  ctx->scene = std::move(*d.scene);
  const OptionsField opt = parse_options_field(r.at(1).text());
  ctx->options = opt.options;
  if (opt.samples) ctx->scene.samples = *opt.samples;
  ctx->options.threads = 1;
  ctx->geo.width = static_cast<int>(to_int(r.at(2)).value_or(0));
  ctx->geo.height = static_cast<int>(to_int(r.at(3)).value_or(0));
  ctx->geo.tile_w = static_cast<int>(to_int(r.at(4)).value_or(1));
  ctx->geo.tile_h = static_cast<int>(to_int(r.at(5)).value_or(1));
  ctx->geo.cols = static_cast<int>(to_int(r.at(6)).value_or(0));
  ctx->geo.rows = static_cast<int>(to_int(r.at(7)).value_or(0));
  ctx->units = cost_units(ctx->scene);
  ctx->world = std::make_unique<World>(ctx->scene);
  std::lock_guard lock(ctx_mu_);
  for (const auto& x : contexts_) {
    if (x->rid == rid) return x;  // another thread built it meanwhile
  }
  contexts_.push_back(ctx);
  if (contexts_.size() > kMaxContexts) contexts_.erase(contexts_.begin());
  return ctx;
}

void RedisJobService::ack(RedisClient& c, const std::string& entry_id) {
  c.pipeline({{"XACK", k("tiles"), kGroup, entry_id}, {"XDEL", k("tiles"), entry_id}});
}

void RedisJobService::fail_render(RedisClient& c, const std::string& rid, const std::string& detail,
                                  const std::string& entry_id, const std::string& type, const std::string& title) {
  const RedisReply r = eval(c, lua::kFail, {rid, std::to_string(now_ms()), detail, entry_id, type, title});
  if (!r.is_error() && (r.text() == "queued" || r.text() == "running")) {
    log({{"event", "render"}, {"render", rid}, {"state", "failed"}, {"error", detail}});
  }
}

bool RedisJobService::over_delivery_limit(RedisClient& c, const std::string& consumer, const std::string& entry_id,
                                          const std::string& rid, int tile) {
  // XAUTOCLAIM counted this delivery; past the limit the tile fails its job.
  const RedisReply p = c.command({"XPENDING", k("tiles"), kGroup, entry_id, entry_id, "1"});
  const auto deliveries = to_int(p.at(0).at(3)).value_or(1);
  log({{"event", "tile_reclaimed"}, {"render", rid}, {"tile", tile}, {"deliveries", deliveries},
       {"consumer", consumer}});
  if (deliveries <= config_.max_deliveries) return false;
  const std::string detail = "tile " + std::to_string(tile) + " of this render was delivered to workers " +
                             std::to_string(deliveries - 1) + " time(s) and no worker finished it: each " +
                             "stopped while rendering it (crashed or was killed); the limit is " +
                             std::to_string(config_.max_deliveries) + " (--max-deliveries)";
  fail_render(c, rid, detail, entry_id);
  return true;
}

// A tile as the tile-done script takes it. A tile is all of its pixels'
// samples in one render_rect, so its sums and sums of squares are whole:
// the worker forms the mean and the variance of the mean itself (the same
// floats as render(), core/render/pixel_variance.h), and with more than one
// sample a pixel the float32 tile carries 6 floats a pixel: the mean's RGB,
// then the variance's RGB (fetch_render_result splits them).
struct RedisJobService::RenderedTile {
  RenderedTile(const PixelRect& r, int samples_per_pixel)
      : rect(r),
        samples(samples_per_pixel),
        pixels(pixel_count() * (samples > 1 ? 6 : 3) * sizeof(float), '\0'),
        ldr(pixel_count() * 3, '\0') {}
  [[nodiscard]] std::size_t pixel_count() const {
    return static_cast<std::size_t>(rect.x1 - rect.x0) * static_cast<std::size_t>(rect.y1 - rect.y0);
  }

  PixelRect rect;
  int samples;
  std::string pixels;  // float32 (host order): the mean's RGB, then with samples > 1 its variance's
  std::string ldr;     // 8-bit RGB
  RectStats stats;
  double sample = 0.0;  // ns per cost unit of this tile, for tile sizing
  Steady::duration render_wall{};
};

void RedisJobService::render_tile(const RenderContext& ctx, RenderedTile& t) {
  const int w = t.rect.x1 - t.rect.x0;
  const int h = t.rect.y1 - t.rect.y0;
  const std::size_t n = static_cast<std::size_t>(w) * h * 3;
  const int samples = t.samples;
  const std::size_t floats_per_pixel = samples > 1 ? 6 : 3;
  std::vector<float> buf(n);
  std::vector<SampleMoments> moments(samples > 1 ? n : 0);
  // CPU time, not wall time: a worker sharing its core with others must
  // not make the cluster cut every tile smaller.
  const double cpu0 = thread_cpu_ns();
  const auto t0 = Steady::now();
  // All of the tile's samples, then their mean (core/render/renderer.h: the same
  // floats as render()).
  t.stats = render_rect(*ctx.world, ctx.options, t.rect, SampleRange{0, samples}, buf.data(),
                        static_cast<std::size_t>(w) * 3, &cut_tiles_, samples > 1 ? moments.data() : nullptr);
  std::vector<float> out(n * floats_per_pixel / 3);
  for (std::size_t p = 0; p < n / 3; ++p) {
    for (std::size_t ch = 0; ch < 3; ++ch) {
      const std::size_t i = p * 3 + ch;
      if (samples > 1) {
        out[p * 6 + 3 + ch] = variance_of_mean(moments[i], samples);
        buf[i] /= static_cast<float>(samples);
        out[p * 6 + ch] = buf[i];
      } else {
        out[i] = buf[i];
      }
    }
  }
  t.render_wall = Steady::now() - t0;
  t.sample = std::clamp((thread_cpu_ns() - cpu0) / (static_cast<double>(w) * h * ctx.units), 0.1, 1e6);
  std::memcpy(t.pixels.data(), out.data(), t.pixels.size());
  for (std::size_t i = 0; i < buf.size(); ++i) t.ldr[i] = static_cast<char>(encode_channel(buf[i], ctx.scene.integrator));
}

bool RedisJobService::hand_back(RedisClient& c, const std::string& consumer, const std::string& entry_id,
                                const std::string& rid, int tile, const RenderedTile& t) {
  // Handing the tile back is idempotent (HSETNX, XACK): retry through a Redis hiccup.
  const auto give_up = Steady::now() + std::max(config_.claim_idle * 2, std::chrono::milliseconds(10000));
  const InFlight keep(*this, consumer, entry_id);  // still ours while we hand it back
  for (;;) {
    const RedisReply done = eval(c, lua::kTileDone,
                                {rid, std::to_string(tile), t.pixels, t.ldr, std::to_string(t.stats.rays), entry_id,
                                 std::to_string(t.sample)});
    if (!done.io_failed()) break;
    if (stopping_.load() || Steady::now() >= give_up) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  tiles_rendered_.fetch_add(1);
  render_ns_.fetch_add(static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(t.render_wall).count()));
  return true;
}

bool RedisJobService::handle_tile(RedisClient& c, const std::string& consumer, const std::string& entry_id,
                                  const std::string& rid, int tile, bool reclaimed) {
  if (reclaimed && over_delivery_limit(c, consumer, entry_id, rid, tile)) return true;
  auto ctx = context(c, rid);
  if (!ctx) {
    ack(c, entry_id);  // the render is over or gone: nothing to do for its tiles
    return true;
  }
  const RedisReply begin = eval(c, lua::kTileBegin, {rid, std::to_string(now_ms())});
  if (begin.io_failed()) return false;
  if (begin.text() != "running") {
    ack(c, entry_id);
    return true;
  }
  const TileGeometry& g = ctx->geo;
  if (tile < 0 || tile >= g.count()) {
    fail_render(c, rid, "tile index " + std::to_string(tile) + " out of range", entry_id);
    return true;
  }
  PixelRect rect;
  rect.x0 = (tile % g.cols) * g.tile_w;
  rect.y0 = (tile / g.cols) * g.tile_h;
  rect.x1 = std::min(rect.x0 + g.tile_w, g.width);
  rect.y1 = std::min(rect.y0 + g.tile_h, g.height);
  RenderedTile t(rect, std::max(1, ctx->scene.samples));
  {
    // At shutdown a tile still running after a grace period is cut short: it
    // stays pending and is reclaimed elsewhere.
    const InFlight busy(*this, consumer, entry_id);
    try {
      render_tile(*ctx, t);
    } catch (const std::exception& e) {
      fail_render(c, rid, std::string("rendering a tile failed: ") + e.what(), entry_id);
      return true;
    }
  }
  if (t.stats.cancelled) return true;
  return hand_back(c, consumer, entry_id, rid, tile, t);
}

RedisJobService::InFlight::InFlight(RedisJobService& s, const std::string& consumer, const std::string& entry_id)
    : service(s), key(consumer + "\n" + entry_id) {
  std::lock_guard lock(service.in_flight_mu_);
  service.in_flight_[key] = {consumer, entry_id};
}

RedisJobService::InFlight::~InFlight() {
  std::lock_guard lock(service.in_flight_mu_);
  service.in_flight_.erase(key);
}

void RedisJobService::heartbeat_loop() {
  // A tile being rendered must not look abandoned, however long it takes:
  // XCLAIM to its own consumer resets its idle time (JUSTID: without counting
  // a delivery). Only the tiles of dead processes go idle past claim_idle.
  RedisClient c(pool_.endpoint(), config_.io_timeout);
  const auto every = std::clamp(config_.claim_idle / 4, std::chrono::milliseconds(5), std::chrono::milliseconds(1000));
  while (!heartbeat_stop_.load()) {
    {
      std::unique_lock lock(in_flight_mu_);
      heartbeat_wake_.wait_for(lock, every, [&] { return heartbeat_stop_.load(); });
    }
    std::vector<Args> cmds;
    {
      std::lock_guard lock(in_flight_mu_);
      for (const auto& [key, e] : in_flight_) cmds.push_back({"XCLAIM", k("tiles"), kGroup, e.first, "0", e.second, "JUSTID"});
    }
    if (!cmds.empty()) c.pipeline(cmds);
  }
}

void RedisJobService::tile_loop(int index) {
  ++live_tile_threads_;
  struct Leave {
    std::atomic<int>& n;
    ~Leave() { --n; }
  } leave{live_tile_threads_};
  RedisClient c(pool_.endpoint(), config_.io_timeout);
  const std::string consumer = process_id_ + "#" + std::to_string(index);
  const std::string stream = k("tiles");
  const std::string idle_ms = std::to_string(config_.claim_idle.count());
  const std::string block_ms = std::to_string(std::clamp<long long>(config_.claim_idle.count() / 4, 20, 500));
  const auto claim_every = std::clamp(config_.claim_idle / 4, std::chrono::milliseconds(20), std::chrono::milliseconds(1000));
  std::uint64_t group_for = 0;  // the connection the group was last ensured on
  auto next_claim = Steady::now();
  // Entries: [id, [field, value, ...]] -> (id, rid, tile)
  auto parse_entry = [](const RedisReply& e, std::string& id, std::string& rid, int& tile) {
    id = e.at(0).text();
    const RedisReply& f = e.at(1);
    tile = -1;
    for (std::size_t i = 0; i + 1 < f.size(); i += 2) {
      if (f.at(i).text() == "r") rid = f.at(i + 1).text();
      if (f.at(i).text() == "t") tile = static_cast<int>(f.at(i + 1).as_int().value_or(-1));
    }
    return !id.empty() && !rid.empty();
  };
  while (!stopping_.load()) {
    if (!c.ensure_connected()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    if (group_for != c.connections()) {
      // A new connection may be to a restarted Redis that lost the group.
      const RedisReply g = c.command({"XGROUP", "CREATE", stream, kGroup, "0", "MKSTREAM"});
      if (g.is_error() && g.str.rfind("BUSYGROUP", 0) != 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
      group_for = c.connections();
    }
    std::string id, rid;
    int tile = -1;
    if (Steady::now() >= next_claim) {
      next_claim = Steady::now() + claim_every;
      const RedisReply r = c.command({"XAUTOCLAIM", stream, kGroup, consumer, idle_ms, "0-0", "COUNT", "1"});
      if (r.is_array() && r.at(1).size() > 0 && parse_entry(r.at(1).at(0), id, rid, tile)) {
        handle_tile(c, consumer, id, rid, tile, true);
        next_claim = Steady::now();  // there may be more
        continue;
      }
      if (r.type == RedisReply::Type::error && r.str.rfind("NOGROUP", 0) == 0) group_for = 0;
    }
    const RedisReply r = c.command({"XREADGROUP", "GROUP", kGroup, consumer, "COUNT", "1", "BLOCK", block_ms,
                                    "STREAMS", stream, ">"});
    const auto t_read = Steady::now();
    if (r.io_failed()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    if (r.type == RedisReply::Type::error) {
      if (r.str.rfind("NOGROUP", 0) == 0) group_for = 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    if (r.is_nil() || r.size() == 0) continue;  // BLOCK timed out
    const RedisReply& entries = r.at(0).at(1);
    for (const auto& e : entries.elements) {
      if (parse_entry(e, id, rid, tile)) handle_tile(c, consumer, id, rid, tile, false);
      else if (!id.empty()) ack(c, id);
    }
    // Wall time of starting, rendering and handing back a tile (the stop log
    // subtracts the rendering; XREADGROUP is left out, as it includes waiting for work).
    loop_ns_.fetch_add(static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Steady::now() - t_read).count()));
  }
  // Leave the group tidy, unless a tile cut short is still pending on this consumer.
  const RedisReply p = c.command({"XPENDING", stream, kGroup, "-", "+", "1", consumer});
  if (p.is_array() && p.size() == 0) c.command({"XGROUP", "DELCONSUMER", stream, kGroup, consumer});
}

}  // namespace rt::server
