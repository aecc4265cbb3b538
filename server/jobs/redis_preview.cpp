// RedisJobService, previews (issue 12): while a render runs, the 8-bit tiles
// the workers have handed back so far, assembled by whichever server is
// asked (the others transparent); once it succeeded, the final PNG. A tile
// is all of its pixels' samples, so with --redis a render is one pass whose
// preview grows tile by tile, and the bytes do not depend on how many
// workers rendered it.

#include <algorithm>

#include "server/jobs/preview_image.h"
#include "server/jobs/redis_job_internal.h"
#include "server/jobs/redis_job_service.h"
#include "server/jobs/redis_lua.h"

namespace rt::server {

using namespace redis_internal;

namespace {
constexpr std::size_t kMaxPreviews = 8;  // renders whose latest preview is kept
}  // namespace

std::shared_ptr<const api::Preview> RedisJobService::partial_preview(RedisClient& c, const std::string& rid,
                                                                     const api::JobStatus& st, const TileGeometry& g) {
  {
    std::lock_guard lock(previews_mu_);
    for (const auto& [r, p] : previews_) {
      if (r == rid && p->seq == st.preview_seq) return p;
    }
  }
  Image8 img;
  img.width = g.width;
  img.height = g.height;
  img.rgb.assign(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height) * 3, 0);
  std::vector<std::uint8_t> rendered(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height), 0);
  std::string error;
  const TileRead read = read_tiles(c, k("ldr:" + rid), g, 3, reinterpret_cast<char*>(img.rgb.data()), error, &rendered);
  if (read == TileRead::io_error) unavailable(RedisReply{RedisReply::Type::io_error, error, 0, {}});
  if (read == TileRead::bad) return nullptr;
  auto p = std::make_shared<api::Preview>();
  p->png = std::make_shared<const std::string>(encode_preview_png(std::move(img), rendered));
  p->pass = 1;
  p->samples = st.samples;
  p->partial = true;
  p->seq = st.preview_seq;
  std::lock_guard lock(previews_mu_);
  previews_.erase(std::remove_if(previews_.begin(), previews_.end(), [&](const auto& e) { return e.first == rid; }),
                  previews_.end());
  previews_.emplace_back(rid, p);
  if (previews_.size() > kMaxPreviews) previews_.erase(previews_.begin());
  return p;
}

api::JobLookup RedisJobService::fetch_preview(RedisClient& c, const std::string& id) {
  api::JobLookup out;
  const RedisReply r = eval(c, lua::kStatus, {id});
  if (r.is_error()) unavailable(r);
  out.status = parse_status(r, out.lookup);
  if (!out.status) return out;
  out.status->id = id;
  if (out.lookup != api::Lookup::found) return out;
  api::JobStatus& st = *out.status;
  out.lookup = api::Lookup::not_ready;
  if (st.state == JobState::succeeded) {
    api::JobLookup res = fetch_result(c, id);
    out.lookup = res.lookup;
    if (res.status) out.status = std::move(res.status);
    if (res.result) {
      auto p = std::make_shared<api::Preview>();
      p->png = std::shared_ptr<const std::string>(res.result, &res.result->png);
      p->pass = out.status->passes;
      p->samples = out.status->samples;
      p->seq = out.status->preview_seq;
      out.preview = std::move(p);
    }
    return out;
  }
  if (st.state != JobState::running || st.preview_seq == 0) return out;
  const RedisReply& rd = r.at(2);
  TileGeometry g;
  g.width = st.width;
  g.height = st.height;
  g.tile_w = static_cast<int>(to_int(rd.at(16)).value_or(1));
  g.tile_h = static_cast<int>(to_int(rd.at(17)).value_or(1));
  g.cols = static_cast<int>(to_int(rd.at(18)).value_or(0));
  g.rows = static_cast<int>(to_int(rd.at(19)).value_or(0));
  if (g.cols <= 0 || g.rows <= 0 || g.tile_w <= 0 || g.tile_h <= 0) return out;
  out.preview = partial_preview(c, r.at(1).at(0).text(), st, g);
  if (out.preview) out.lookup = api::Lookup::found;
  return out;
}

}  // namespace rt::server
