#pragma once
// The shared job queue on Redis (`rt-server --redis redis://host:port`):
// every server and `--worker-only` process that points at one Redis renders
// tiles of any job, and any server answers for any job. docs/SCALE_OUT.md
// has the picture; the layout, with P the key prefix (default "rt:"):
//
//   P job:{id}       hash   one submission: render id, created_ms, warnings
//                           (JSON), shared, cancelled, deleted, version
//   P render:{rid}   hash   one render, shared by every job with its scene key:
//                           state, done / total tiles, tiling, timings, rays,
//                           error, refs (jobs still interested), records (job
//                           records pointing here), version; the scene as
//                           canonical JSON while it is active
//   P jobsof:{rid}   set    job ids of the render
//   P bykey:{key}    string render id of an active or retained render (sharing)
//   P jobs           zset   job ids by created_ms (listing, record trimming)
//   P active         set    renders queued or running
//   P queued         set    renders no tile of which has started (queue depth)
//   P tiles          stream one entry {r: rid, t: tile index} per tile; group
//                           "workers". Entries are XDEL'd once done, so the
//                           stream holds only work not yet finished
//   P tileids:{rid}  list   the render's stream entry ids: cancel XDELs them
//   P tiles:{rid}    hash   tile index -> its float32 RGB pixels (HSETNX: a
//                           tile rendered twice after a reclaim counts once);
//                           above 1 sample a pixel, 6 floats a pixel: the
//                           mean's RGB, then the variance of the mean's RGB
//   P ldr:{rid}      hash   tile index -> the same pixels as 8-bit RGB (to_8bit
//                           is per channel): all the assembler downloads
//   P lease:{rid}    string the process assembling the render, PX lease_ms,
//                           renewed by it; any process takes over a lapsed one
//   P result:{rid}:png string, PX retention: the PNG the assembler encoded
//   P result:{rid}:hdr hash, PX retention: tiles:{rid} renamed, so the float32
//                           image is never copied whole; the 8-bit image is
//                           derived from it where a server needs it
//   P retained       zset   succeeded renders by finished_ms; with
//   P retained_bytes        the count / bytes / age limits of retention
//   P diff:{id}      string a compare's diff PNG, PX retention
//   P gone:{id}      string a trimmed job id (410 rather than 404), EX 1 day
//   P calib          string ns per cost unit of a pixel, an average the
//                           workers keep up to date: tiles are sized from it
//   P epoch          string random, set when first missing: a changed or
//                           missing epoch means Redis lost its data (restart
//                           without persistence), so owners re-create their
//                           active renders from what they hold in memory
//
// Life of a job: submit() runs one script that joins an existing render with
// the same key or creates the render, XADDs its tiles and takes its lease.
// Tile threads (in every process, `--tile-workers` of them) XREADGROUP one
// entry at a time, mark the render running, render_rect() the tile on their
// own thread, and hand the pixels back in a script that also XACKs and
// XDELs the entry. They XAUTOCLAIM entries idle longer than claim_idle (their
// worker died mid-tile); an entry delivered more than max_deliveries times
// fails its render with an error that says so; a heartbeat thread keeps the
// entries a live process is rendering from looking idle (XCLAIM JUSTID to
// itself), so only a dead worker's tiles are reclaimed. The lease holder (the
// accepting server, or whoever took over when its lease lapsed) polls its
// renders, assembles the image once every tile is in, and publishes the
// result. Every state change bumps a version: status versions are render
// version + job version, as in the in-process queue, so SSE ids grow.
//
// All Redis keys live on one Redis server (no Cluster): the scripts touch
// keys they compute themselves. Tile pixels travel as host-order float32, so
// all processes of one deployment must share the byte order (they do: x86-64
// and arm64 are both little-endian).
//
// When Redis cannot be reached, the JobService calls the HTTP routes make
// throw RedisUnavailable (the routes' guard answers 503 with Retry-After and its message);
// wait_for_change() never throws, as it runs inside an event stream.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/http/job_service.h"
#include "server/jobs/local_job_service.h"
#include "server/jobs/redis_client.h"

namespace rt::server {

struct RedisQueueConfig {
  std::string prefix = "rt:";          // key prefix: several deployments may share one Redis
  bool worker_only = false;            // render tiles (and take over assembly), serve no HTTP
  int tile_workers = -1;               // tile-rendering threads; -1 = all hardware threads, 0 = none
  std::chrono::milliseconds tile_target{50};   // wall time one tile should take on one thread
  std::chrono::milliseconds claim_idle{5000};  // a pending tile idle this long is reclaimed
  int max_deliveries = 3;              // deliveries of one tile before it fails its job
  std::chrono::milliseconds lease{3000};       // assembly lease; lapsed = taken over
  std::chrono::milliseconds io_timeout{3000};  // connect / socket timeout of each Redis call
};

class RedisUnavailable : public api::ServiceUnavailable {
 public:
  using api::ServiceUnavailable::ServiceUnavailable;
};

class RedisJobService final : public api::JobService {
 public:
  // `queue` gives the limits shared with the in-process queue (capacity,
  // retention, job records, log); its workers / render_threads are unused.
  // Connects and checks the Redis version (streams with XAUTOCLAIM need 6.2);
  // on failure returns nullptr with `error` set.
  static std::unique_ptr<RedisJobService> create(const std::string& url, RedisQueueConfig config,
                                                 LocalQueueConfig queue, std::string& error);
  ~RedisJobService() override;
  RedisJobService(const RedisJobService&) = delete;
  RedisJobService& operator=(const RedisJobService&) = delete;

  api::SubmitResult submit(api::SubmitRequest request) override;
  api::JobLookup lookup(const std::string& id, api::Want what) override;
  std::vector<api::JobStatus> list(std::size_t limit, std::optional<api::JobState> state) override;
  api::JobLookup cancel(const std::string& id) override;
  api::JobLookup wait_for_change(const std::string& id, std::uint64_t seen, std::chrono::milliseconds timeout) override;
  void set_diff(const std::string& id, std::string png) override;
  std::optional<std::string> diff(const std::string& id) override;
  api::QueueStats stats() override;
  // Waits until this process holds no assembly lease (the renders it
  // accepted or took over are done), up to the deadline.
  bool wait_idle(std::chrono::steady_clock::time_point deadline) override;
  // Stops the tile threads (a tile cut short stays pending and is reclaimed
  // elsewhere) and the assembler, and hands this process's leases back so
  // another process takes the renders over at once: unlike the in-process
  // queue, stopping one process does not cancel the cluster's jobs.
  void cancel_all_and_stop() override;

  [[nodiscard]] const std::string& process_id() const { return process_id_; }
  [[nodiscard]] int tile_threads() const { return static_cast<int>(tile_threads_.size()); }
  [[nodiscard]] std::string redis_url() const { return pool_.endpoint().url(); }

 private:
  struct TileGeometry {
    int width = 0, height = 0;
    int tile_w = 0, tile_h = 0, cols = 0, rows = 0;
    [[nodiscard]] int count() const { return cols * rows; }
  };
  // A render this process holds the lease of: what it needs to assemble it,
  // and to re-create it (and its jobs) if Redis loses its data.
  struct Owned {
    std::string rid, key, scene_json, dlc;
    Integrator integrator = Integrator::whitted;
    TileGeometry geo;
    std::uint64_t version = 1;               // last seen: a re-created render continues above it
    bool needs_restore = false;              // Redis lost its data since we last saw the render
    std::map<std::string, std::map<std::string, std::string>> jobs;  // job id -> hash fields
    std::chrono::steady_clock::time_point next_jobs_refresh{};
    std::chrono::steady_clock::time_point lease_renewed{};
  };
  // A render as a tile thread needs it: the World is built once per process.
  struct RenderContext;

  RedisJobService(RedisEndpoint endpoint, RedisQueueConfig config, LocalQueueConfig queue);

  [[nodiscard]] static double cost_units(const Scene& scene);
  [[nodiscard]] TileGeometry tiling(const Scene& scene) const;
  // Runs one of the scripts of jobs/lua/ (lua::k..., by its address), with the key prefix as ARGV[1].
  RedisReply eval(RedisClient& c, const char* script, std::vector<std::string> args);
  [[noreturn]] void unavailable(const RedisReply& r) const;
  // The three kinds of lookup(): the status alone (also remembered for
  // wait_for_change() during an outage), with the result, with the preview.
  api::JobLookup fetch_status(RedisClient& c, const std::string& id);
  api::JobLookup fetch_result(RedisClient& c, const std::string& id);
  api::JobLookup fetch_preview(RedisClient& c, const std::string& id);
  std::optional<api::JobStatus> parse_status(const RedisReply& r, api::Lookup& lookup) const;
  // `samples` per pixel: above 1 the float32 tiles carry the variance of the mean too.
  std::shared_ptr<const api::RenderResult> fetch_render_result(RedisClient& c, const std::string& rid,
                                                                Integrator integrator, const TileGeometry& geometry,
                                                                int samples);
  enum class TileRead : std::uint8_t { ok, io_error, bad };
  // Reads the tiles of hash `key` into an image of `pixel_bytes` a pixel, rows top to bottom.
  // With `rendered` (one flag a pixel, zeroed by the caller) a missing tile is
  // no error: its pixels keep flag 0, the others get 1.
  TileRead read_tiles(RedisClient& c, const std::string& key, const TileGeometry& g, std::size_t pixel_bytes, char* dst,
                      std::string& error, std::vector<std::uint8_t>* rendered = nullptr);

  // The preview of a running render: its 8-bit tiles done so far (others transparent).
  std::shared_ptr<const api::Preview> partial_preview(RedisClient& c, const std::string& rid, const api::JobStatus& st,
                                                      const TileGeometry& g);

  void tile_loop(int index);
  void heartbeat_loop();
  // Marks a stream entry as being worked on by this process (for heartbeat_loop) while in scope.
  struct InFlight {
    InFlight(RedisJobService& s, const std::string& consumer, const std::string& entry_id);
    ~InFlight();
    InFlight(const InFlight&) = delete;
    InFlight& operator=(const InFlight&) = delete;
    RedisJobService& service;
    std::string key;
  };
  bool handle_tile(RedisClient& c, const std::string& consumer, const std::string& entry_id, const std::string& rid,
                   int tile, bool reclaimed);
  // The steps of handle_tile(): a reclaimed tile delivered too often fails
  // its render (true then); the tile rendered into `t` (which is sized for
  // its rect); the tile handed back, retrying through Redis hiccups (false
  // when it gave up).
  struct RenderedTile;
  bool over_delivery_limit(RedisClient& c, const std::string& consumer, const std::string& entry_id,
                           const std::string& rid, int tile);
  void render_tile(const RenderContext& ctx, RenderedTile& t);
  bool hand_back(RedisClient& c, const std::string& consumer, const std::string& entry_id, const std::string& rid,
                 int tile, const RenderedTile& t);
  std::shared_ptr<RenderContext> context(RedisClient& c, const std::string& rid);
  // Fails an active render (no-op for one that is over); acknowledges `entry_id` when given.
  void fail_render(RedisClient& c, const std::string& rid, const std::string& detail, const std::string& entry_id = "",
                   const std::string& type = "/problems/internal", const std::string& title = "Render failed");
  void ack(RedisClient& c, const std::string& entry_id);

  void owner_loop();
  void poll_owned(RedisClient& c);
  void renew_leases(RedisClient& c);
  void take_over(RedisClient& c);
  bool adopt(RedisClient& c, const std::string& rid);
  void assemble(RedisClient& c, Owned& o);
  void restore(RedisClient& c, Owned& o);
  void maintenance(RedisClient& c);
  void sweep_consumers(RedisClient& c);
  bool check_epoch(RedisClient& c);  // true when Redis lost its data since we last looked

  void log(nlohmann::json record) const;
  std::string new_id();
  [[nodiscard]] std::string k(std::string_view suffix) const { return config_.prefix + std::string(suffix); }

  RedisQueueConfig config_;
  LocalQueueConfig queue_;
  RedisPool pool_;
  std::string process_id_;                 // host:pid:random, names consumers and leases

  std::atomic<bool> stopping_{false};
  std::atomic<bool> cut_tiles_{false};     // render_rect's cancel token: set late in a stop
  std::atomic<int> live_tile_threads_{0};
  std::atomic<double> calib_ns_{0.0};      // measured ns per cost unit (P calib); 0 = not yet
  std::atomic<std::uint64_t> tiles_rendered_{0}, render_ns_{0}, loop_ns_{0};  // the stop log's tile_stats

  mutable std::mutex mu_;                  // guards what follows
  std::condition_variable owner_wake_;     // a render was submitted, or stopping
  std::unordered_map<std::string, std::shared_ptr<Owned>> owned_;  // rid -> render; added by submit(), else the owner thread's
  std::string epoch_;
  std::uint64_t id_counter_ = 0;
  std::uint64_t id_salt_;
  std::uint64_t rays_total_ = 0, renders_total_ = 0, shared_total_ = 0;  // this process's share
  std::vector<std::uint64_t> seconds_counts_;
  double seconds_sum_ = 0.0;
  std::chrono::steady_clock::time_point stats_at_{};
  api::QueueStats stats_cache_;
  std::unordered_map<std::string, api::JobStatus> last_status_;  // for wait_for_change during an outage

  std::mutex ctx_mu_;
  std::vector<std::shared_ptr<RenderContext>> contexts_;  // most recent last; a few renders

  std::mutex results_mu_;
  std::vector<std::pair<std::string, std::shared_ptr<const api::RenderResult>>> results_;  // rid -> result, newest last
  std::size_t results_bytes_ = 0;

  // Previews of running renders assembled from their tiles, a few, newest
  // last: one per render and tile count, however many clients ask.
  std::mutex previews_mu_;
  std::vector<std::pair<std::string, std::shared_ptr<const api::Preview>>> previews_;

  std::chrono::steady_clock::time_point next_sweep_{};  // the owner thread's

  std::mutex in_flight_mu_;
  std::condition_variable heartbeat_wake_;
  std::map<std::string, std::pair<std::string, std::string>> in_flight_;  // -> (consumer, entry id)
  std::atomic<bool> heartbeat_stop_{false};

  std::vector<std::thread> tile_threads_;
  std::thread heartbeat_thread_;
  std::thread owner_thread_;
};

}  // namespace rt::server
