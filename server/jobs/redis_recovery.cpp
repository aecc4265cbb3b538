// RedisJobService, recovery: leases, take-over of a dead owner's renders, a Redis that lost its data.
// (The class is split by role across server/jobs/redis_*.cpp: see redis_job_internal.h.)
#include "server/jobs/redis_job_service.h"

#include <algorithm>

#include "core/integrators/integrator_name.h"
#include "server/jobs/redis_job_internal.h"
#include "server/jobs/redis_lua.h"

namespace rt::server {

using namespace redis_internal;

bool RedisJobService::check_epoch(RedisClient& c) {
  std::string fresh = std::to_string(id_salt_) + "-" + std::to_string(now_ms());
  auto r = c.pipeline({{"SET", k("epoch"), fresh, "NX"}, {"GET", k("epoch")}});
  if (r[1].is_error() || r[1].is_nil()) return false;
  std::lock_guard lock(mu_);
  const bool lost = !epoch_.empty() && r[1].str != epoch_;
  epoch_ = r[1].str;
  if (lost) {
    for (auto& [rid, o] : owned_) o->needs_restore = true;
  }
  return lost;
}

void RedisJobService::renew_leases(RedisClient& c) {
  std::vector<std::shared_ptr<Owned>> owned;
  {
    std::lock_guard lock(mu_);
    for (const auto& [rid, o] : owned_) owned.push_back(o);
  }
  for (const auto& o : owned) {
    const RedisReply r = eval(c, lua::kRenew, {o->rid, process_id_, std::to_string(config_.lease.count())});
    if (r.io_failed()) return;
    // -1: the render hash is missing; poll_owned() decides whether to re-create it.
    if (to_int(r).value_or(1) == 0) {
      // Another process holds it (we stalled past the lease), or the render is over.
      std::lock_guard lock(mu_);
      owned_.erase(o->rid);
      continue;
    }
    o->lease_renewed = Steady::now();
  }
}

void RedisJobService::take_over(RedisClient& c) {
  const RedisReply active = c.command({"SMEMBERS", k("active")});
  if (!active.is_array() || active.size() == 0) return;
  std::vector<std::string> candidates;
  {
    std::lock_guard lock(mu_);
    for (const auto& rid : active.elements) {
      if (!owned_.count(rid.str)) candidates.push_back(rid.str);
    }
  }
  if (candidates.empty()) return;
  std::vector<Args> cmds;
  const std::string lease_ms = std::to_string(config_.lease.count());
  for (const auto& rid : candidates) cmds.push_back({"SET", k("lease:" + rid), process_id_, "NX", "PX", lease_ms});
  auto replies = c.pipeline(cmds);
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (replies[i].type == RedisReply::Type::status && replies[i].str == "OK") adopt(c, candidates[i]);
  }
}

bool RedisJobService::adopt(RedisClient& c, const std::string& rid) {
  const RedisReply r = c.command({"HMGET", k("render:" + rid), "state", "key", "scene", "dlc", "integrator", "width",
                                  "height", "tw", "th", "cols", "rows", "version", "owner"});
  const std::string state = r.at(0).text();
  if (r.is_error() || (state != "queued" && state != "running")) {
    eval(c, lua::kRelease, {rid, process_id_});
    return false;
  }
  auto o = std::make_shared<Owned>();
  o->rid = rid;
  o->key = r.at(1).text();
  o->scene_json = r.at(2).text();
  o->dlc = r.at(3).text();
  o->integrator = integrator_from_name(r.at(4).text()).value_or(Integrator::whitted);
  o->geo.width = static_cast<int>(to_int(r.at(5)).value_or(0));
  o->geo.height = static_cast<int>(to_int(r.at(6)).value_or(0));
  o->geo.tile_w = static_cast<int>(to_int(r.at(7)).value_or(1));
  o->geo.tile_h = static_cast<int>(to_int(r.at(8)).value_or(1));
  o->geo.cols = static_cast<int>(to_int(r.at(9)).value_or(0));
  o->geo.rows = static_cast<int>(to_int(r.at(10)).value_or(0));
  o->version = static_cast<std::uint64_t>(to_int(r.at(11)).value_or(1));
  o->lease_renewed = Steady::now();
  c.command({"HSET", k("render:" + rid), "owner", process_id_});
  log({{"event", "render"}, {"render", rid}, {"state", "taken_over"}, {"from", r.at(12).text()}});
  std::lock_guard lock(mu_);
  owned_[rid] = std::move(o);
  return true;
}

void RedisJobService::restore(RedisClient& c, Owned& o) {
  nlohmann::json jobs = nlohmann::json::array();
  for (const auto& [id, fields] : o.jobs) jobs.push_back({{"id", id}, {"fields", fields}});
  const RedisReply r =
      eval(c, lua::kRestore,
           {o.rid, o.key, std::to_string(now_ms()), o.scene_json, o.dlc, std::string(integrator_name(o.integrator)),
            std::to_string(o.geo.width), std::to_string(o.geo.height), std::to_string(o.geo.tile_w),
            std::to_string(o.geo.tile_h), std::to_string(o.geo.cols), std::to_string(o.geo.rows), process_id_,
            std::to_string(config_.lease.count()), std::to_string(o.version + 1), jobs.dump()});
  if (r.io_failed()) return;
  o.needs_restore = false;
  log({{"event", "render"}, {"render", o.rid}, {"state", "restored"}, {"result", r.text()}, {"jobs", o.jobs.size()},
       {"detail", "Redis lost its data (restarted without persistence?): re-queued the render and its tiles"}});
  if (r.text() != "restored" && r.text() != "exists") {
    std::lock_guard lock(mu_);
    owned_.erase(o.rid);
  }
}

void RedisJobService::sweep_consumers(RedisClient& c) {
  // Consumers of processes that died (kill -9 leaves them in the group):
  // once they hold no pending tile and have been idle an hour, forget them.
  const RedisReply r = c.command({"XINFO", "CONSUMERS", k("tiles"), kGroup});
  if (!r.is_array()) return;
  for (const auto& consumer : r.elements) {
    std::string name;
    long long pending = 1, idle = 0;
    for (std::size_t i = 0; i + 1 < consumer.size(); i += 2) {
      const std::string& f = consumer.at(i).text();
      if (f == "name") name = consumer.at(i + 1).text();
      else if (f == "pending") pending = consumer.at(i + 1).as_int().value_or(1);
      else if (f == "idle") idle = consumer.at(i + 1).as_int().value_or(0);
    }
    if (!name.empty() && pending == 0 && idle > 3600 * 1000) c.command({"XGROUP", "DELCONSUMER", k("tiles"), kGroup, name});
  }
}

}  // namespace rt::server
