// RedisJobService, the assembler: the owner of a render gathers its tiles into the result; housekeeping.
// (The class is split by role across server/jobs/redis_*.cpp: see redis_job_internal.h.)
#include "server/jobs/redis_job_service.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/image/image_io.h"
#include "server/jobs/redis_job_internal.h"
#include "server/jobs/redis_lua.h"

namespace rt::server {

using namespace redis_internal;

// ---- assembling -------------------------------------------------------------

void RedisJobService::owner_loop() {
  RedisClient c(pool_.endpoint(), config_.io_timeout);
  const auto renew_every = std::max(config_.lease / 3, std::chrono::milliseconds(50));
  const auto takeover_every = std::max(config_.lease / 2, std::chrono::milliseconds(100));
  auto next_renew = Steady::now() + renew_every;
  auto next_takeover = Steady::now();
  auto next_maintenance = Steady::now();
  while (!stopping_.load()) {
    {
      std::unique_lock lock(mu_);
      owner_wake_.wait_for(lock, kPoll, [&] { return stopping_.load(); });
    }
    if (stopping_.load()) break;
    if (!c.ensure_connected()) continue;
    poll_owned(c);
    const auto now = Steady::now();
    if (now >= next_renew) {
      next_renew = now + renew_every;
      renew_leases(c);
    }
    if (now >= next_takeover) {
      next_takeover = now + takeover_every;
      if (!draining()) take_over(c);
    }
    if (now >= next_maintenance) {
      next_maintenance = now + std::chrono::seconds(1);
      maintenance(c);
    }
  }
  // Hand the leases back: another process takes the renders over at once.
  std::vector<std::string> rids;
  {
    std::lock_guard lock(mu_);
    for (const auto& [rid, o] : owned_) rids.push_back(rid);
    owned_.clear();
  }
  for (const auto& rid : rids) {
    eval(c, lua::kRelease, {rid, process_id_});
    log({{"event", "render"}, {"render", rid}, {"state", "handed_over"}});
  }
}

void RedisJobService::poll_owned(RedisClient& c) {
  std::vector<std::shared_ptr<Owned>> owned;
  {
    std::lock_guard lock(mu_);
    for (const auto& [rid, o] : owned_) owned.push_back(o);
  }
  if (owned.empty()) return;
  std::vector<Args> cmds;
  for (const auto& o : owned) {
    cmds.push_back({"HMGET", k("render:" + o->rid), "state", "done", "total", "version", "started_ms"});
  }
  const long long limit_ms = std::chrono::duration_cast<std::chrono::milliseconds>(queue_.max_render_time).count();
  auto replies = c.pipeline(cmds);
  bool epoch_checked = false;
  for (std::size_t i = 0; i < owned.size(); ++i) {
    Owned& o = *owned[i];
    const RedisReply& r = replies[i];
    if (r.is_error()) return;  // Redis away: look again next time
    auto drop = [&] {
      std::lock_guard lock(mu_);
      owned_.erase(o.rid);
    };
    if (r.at(0).is_nil()) {
      // An active render is deleted only with Redis's data (a restart without
      // persistence): the changed epoch says so, and then we re-create it.
      if (!epoch_checked) {
        epoch_checked = true;
        check_epoch(c);
      }
      if (o.needs_restore) restore(c, o);
      else drop();
      continue;
    }
    o.version = static_cast<std::uint64_t>(to_int(r.at(3)).value_or(static_cast<long long>(o.version)));
    const std::string state = r.at(0).text();
    if (state != "queued" && state != "running") {
      drop();
      continue;
    }
    if (state == "running" && r.at(1).text() == r.at(2).text()) {
      assemble(c, o);
    } else if (state == "running" && limit_ms > 0 && now_ms() - to_int(r.at(4)).value_or(now_ms()) > limit_ms) {
      // As the in-process watchdog: a scene can ask for more rays than any deadline allows.
      fail_render(c, o.rid,
                  "the render ran longer than the limit of " + std::to_string(queue_.max_render_time.count()) +
                      " s and was stopped",
                  "", "/problems/render-time-limit", "Render time limit exceeded");
    }
  }
  // Keep a copy of each render's job records for restore().
  const auto now = Steady::now();
  for (const auto& o : owned) {
    if (now < o->next_jobs_refresh) continue;
    o->next_jobs_refresh = now + std::chrono::seconds(1);
    const RedisReply ids = c.command({"SMEMBERS", k("jobsof:" + o->rid)});
    if (!ids.is_array()) continue;
    std::vector<Args> gets;
    for (const auto& id : ids.elements) gets.push_back({"HGETALL", k("job:" + id.str)});
    auto jobs = c.pipeline(gets);
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      if (!jobs[i].is_array() || jobs[i].size() == 0) continue;
      auto& fields = o->jobs[ids.elements[i].str];
      fields.clear();
      for (std::size_t f = 0; f + 1 < jobs[i].size(); f += 2) fields[jobs[i].at(f).str] = jobs[i].at(f + 1).str;
    }
  }
}

RedisJobService::TileRead RedisJobService::read_tiles(RedisClient& c, const std::string& key, const TileGeometry& g,
                                                      std::size_t pixel_bytes, char* dst, std::string& error,
                                                      std::vector<std::uint8_t>* rendered) {
  // In chunks, so no reply holds more than a few MB.
  constexpr int kChunk = 64;
  const std::size_t row_bytes = static_cast<std::size_t>(g.width) * pixel_bytes;
  for (int first = 0; first < g.count(); first += kChunk) {
    Args cmd = {"HMGET", key};
    const int last = std::min(g.count(), first + kChunk);
    for (int t = first; t < last; ++t) cmd.push_back(std::to_string(t));
    const RedisReply r = c.command(cmd);
    if (r.is_error()) {
      error = r.str;
      return r.io_failed() ? TileRead::io_error : TileRead::bad;
    }
    for (int t = first; t < last; ++t) {
      const RedisReply& px = r.at(static_cast<std::size_t>(t - first));
      const int x0 = (t % g.cols) * g.tile_w, y0 = (t / g.cols) * g.tile_h;
      const int w = std::min(x0 + g.tile_w, g.width) - x0, h = std::min(y0 + g.tile_h, g.height) - y0;
      const std::size_t tile_row = static_cast<std::size_t>(w) * pixel_bytes;
      if (rendered != nullptr && px.is_nil()) continue;  // not done yet
      if (px.type != RedisReply::Type::string || px.str.size() != tile_row * static_cast<std::size_t>(h)) {
        error = "tile " + std::to_string(t) + " is missing or has the wrong size";
        return TileRead::bad;
      }
      for (int y = 0; y < h; ++y) {
        std::memcpy(dst + static_cast<std::size_t>(y0 + y) * row_bytes + static_cast<std::size_t>(x0) * pixel_bytes,
                    px.str.data() + static_cast<std::size_t>(y) * tile_row, tile_row);
        if (rendered != nullptr) {
          std::fill_n(rendered->begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(y0 + y) * g.width + x0), w,
                      std::uint8_t{1});
        }
      }
    }
  }
  return TileRead::ok;
}

void RedisJobService::assemble(RedisClient& c, Owned& o) {
  const auto t0 = Steady::now();
  const TileGeometry& g = o.geo;
  // The workers sent 8-bit tiles beside the float32 ones (to_8bit is per
  // channel): the PNG needs only those, and the float32 tiles never move again.
  Image8 ldr;
  ldr.width = g.width;
  ldr.height = g.height;
  ldr.rgb.assign(static_cast<std::size_t>(g.width) * g.height * 3, 0);
  std::string error;
  const TileRead read = read_tiles(c, k("ldr:" + o.rid), g, 3, reinterpret_cast<char*>(ldr.rgb.data()), error);
  if (read == TileRead::io_error) return;  // the next poll tries again
  if (read == TileRead::bad) {
    fail_render(c, o.rid, "assembling the image failed: " + error);
    return;
  }
  const std::string png = encode_png(ldr);
  // As RenderResult::bytes(); above one sample a pixel the variance doubles the floats.
  const bool has_variance = parse_options_field(o.dlc).samples.value_or(1) > 1;
  const std::size_t bytes = ldr.rgb.size() * (1 + (has_variance ? 2 : 1) * sizeof(float)) + png.size();
  const auto age_ms = std::chrono::duration_cast<std::chrono::milliseconds>(queue_.max_result_age).count();
  // Keys outlive the retention age a little: eviction by age is the maintenance pass's job.
  const long long ttl = queue_.max_results == 0 || age_ms == 0 ? 0 : age_ms + 60000;
  const RedisReply r =
      eval(c, lua::kFinish,
           {o.rid, std::to_string(now_ms()), png, std::to_string(ttl), std::to_string(bytes),
            std::to_string(queue_.max_results), std::to_string(queue_.max_result_bytes), std::to_string(age_ms)});
  if (r.io_failed()) return;
  const std::string state = r.at(0).text();
  {
    std::lock_guard lock(mu_);
    owned_.erase(o.rid);
    if (state == "succeeded") {
      const double ms = static_cast<double>(to_int(r.at(1)).value_or(0));
      const auto rays = static_cast<std::uint64_t>(to_int(r.at(2)).value_or(0));
      ++renders_total_;
      rays_total_ += rays;
      const double secs = ms / 1000.0;
      std::size_t b = 0;
      while (b < std::size(api::kRenderSecondsBuckets) && secs > api::kRenderSecondsBuckets[b]) ++b;
      ++seconds_counts_[b];
      seconds_sum_ += secs;
    }
  }
  log({{"event", "render"}, {"render", o.rid}, {"key", o.key.substr(0, 16)}, {"state", state},
       {"render_ms", to_int(r.at(1)).value_or(0)}, {"rays", to_int(r.at(2)).value_or(0)}, {"tiles", g.count()},
       {"assemble_ms", std::chrono::duration<double, std::milli>(Steady::now() - t0).count()}});
}

void RedisJobService::maintenance(RedisClient& c) {
  if (Steady::now() >= next_sweep_) {
    next_sweep_ = Steady::now() + std::chrono::minutes(1);
    sweep_consumers(c);
  }
  if (const auto calib = c.command({"GET", k("calib")}); calib.type == RedisReply::Type::string) {
    const double v = std::strtod(calib.str.c_str(), nullptr);
    if (v > 0.0 && std::isfinite(v)) calib_ns_.store(v);
  }
  // Retention is the servers' setting (--retain-*): workers leave eviction to them.
  if (!config_.worker_only) {
    const auto age_ms = std::chrono::duration_cast<std::chrono::milliseconds>(queue_.max_result_age).count();
    eval(c, lua::kEvict, {std::to_string(now_ms()), std::to_string(queue_.max_results),
                          std::to_string(queue_.max_result_bytes), std::to_string(age_ms)});
  }
  // Forget results evicted elsewhere: a cached result must not outlive its retention.
  std::vector<std::string> rids;
  {
    std::lock_guard lock(results_mu_);
    for (const auto& [rid, r] : results_) rids.push_back(rid);
  }
  if (rids.empty()) return;
  std::vector<Args> cmds;
  for (const auto& rid : rids) cmds.push_back({"EXISTS", k("result:" + rid + ":png")});
  auto replies = c.pipeline(cmds);
  std::lock_guard lock(results_mu_);
  for (std::size_t i = 0; i < rids.size(); ++i) {
    if (replies[i].type != RedisReply::Type::integer || replies[i].integer != 0) continue;
    auto it = std::find_if(results_.begin(), results_.end(), [&](const auto& p) { return p.first == rids[i]; });
    if (it == results_.end()) continue;
    results_bytes_ -= it->second->bytes();
    results_.erase(it);
  }
}

}  // namespace rt::server
