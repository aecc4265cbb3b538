#pragma once
// The Lua scripts of the Redis job store (see redis_job_service.h for the key
// layout). Each runs atomically on the Redis server, so a state change and
// its bookkeeping (sets, counters, the tile stream) never drift apart, and no
// two processes interleave half-done updates. ARGV[1] is always the key
// prefix; the other arguments are listed above each script.

namespace rt::server::lua {

// Shared helpers, prepended to every script.
inline constexpr const char* kPrelude = R"LUA(
local P = ARGV[1]
local STREAM = P .. 'tiles'
local GROUP = 'workers'
local function rkey(rid) return P .. 'render:' .. rid end
local function drop_key(rid)
  local key = redis.call('HGET', rkey(rid), 'key')
  if key and redis.call('GET', P .. 'bykey:' .. key) == rid then redis.call('DEL', P .. 'bykey:' .. key) end
end
local function drop_tiles(rid)
  local ids = redis.call('LRANGE', P .. 'tileids:' .. rid, 0, -1)
  for i = 1, #ids, 500 do
    redis.call('XDEL', STREAM, unpack(ids, i, math.min(i + 499, #ids)))
  end
  redis.call('DEL', P .. 'tileids:' .. rid, P .. 'tiles:' .. rid, P .. 'ldr:' .. rid, P .. 'lease:' .. rid)
end
-- An active render ends without a result (failed or cancelled).
local function stop_render(rid, state, etype, etitle, edetail, now)
  local r = rkey(rid)
  redis.call('HSET', r, 'state', state, 'finished_ms', now, 'err_type', etype, 'err_title', etitle, 'err_detail', edetail)
  local started = redis.call('HGET', r, 'started_ms')
  if started then redis.call('HSET', r, 'render_ms', tonumber(now) - tonumber(started)) end
  redis.call('HDEL', r, 'scene')
  redis.call('HINCRBY', r, 'version', 1)
  redis.call('SREM', P .. 'active', rid)
  redis.call('SREM', P .. 'queued', rid)
  drop_key(rid)
  drop_tiles(rid)
end
-- A succeeded render loses its result (retention, or its last job deleted).
local function evict(rid)
  local r = rkey(rid)
  if redis.call('ZREM', P .. 'retained', rid) == 1 then
    redis.call('DECRBY', P .. 'retained_bytes', tonumber(redis.call('HGET', r, 'bytes') or '0'))
  end
  redis.call('DEL', P .. 'result:' .. rid .. ':png', P .. 'result:' .. rid .. ':hdr')
  if redis.call('EXISTS', r) == 1 and redis.call('HGET', r, 'evicted') ~= '1' then
    redis.call('HSET', r, 'evicted', '1')
    redis.call('HINCRBY', r, 'version', 1)
  end
  drop_key(rid)
end
local function evict_over(now, max_results, max_bytes, max_age_ms)
  local evicted = 0
  while true do
    local oldest = redis.call('ZRANGE', P .. 'retained', 0, 0, 'WITHSCORES')
    if #oldest == 0 then return evicted end
    local n = redis.call('ZCARD', P .. 'retained')
    local bytes = tonumber(redis.call('GET', P .. 'retained_bytes') or '0')
    if n <= max_results and bytes <= max_bytes and tonumber(oldest[2]) >= now - max_age_ms then return evicted end
    evict(oldest[1])
    evicted = evicted + 1
  end
end
-- A new render in state queued with its tiles on the stream and its lease taken.
local function create_render(rid, key, now, scene, dlc, integrator, w, h, tw, th, cols, rows, owner, lease_ms, version)
  local total = tonumber(cols) * tonumber(rows)
  redis.call('HSET', rkey(rid), 'key', key, 'scene', scene, 'dlc', dlc, 'integrator', integrator,
             'width', w, 'height', h, 'tw', tw, 'th', th, 'cols', cols, 'rows', rows, 'total', total,
             'done', 0, 'rays', 0, 'state', 'queued', 'version', version, 'refs', 0, 'records', 0,
             'created_ms', now, 'owner', owner)
  redis.call('SADD', P .. 'active', rid)
  redis.call('SADD', P .. 'queued', rid)
  redis.call('SET', P .. 'bykey:' .. key, rid, 'NX')
  redis.call('SET', P .. 'lease:' .. rid, owner, 'PX', lease_ms)
  local tl = P .. 'tileids:' .. rid
  for t = 0, total - 1 do
    redis.call('RPUSH', tl, redis.call('XADD', STREAM, '*', 'r', rid, 't', t))
  end
end
)LUA";

// ARGV: 2 job id, 3 new render id, 4 key, 5 now_ms, 6 warnings JSON, 7 queue capacity,
// 8 scene JSON, 9 depth-limit colour, 10 integrator, 11 width, 12 height, 13 tile w, 14 tile h,
// 15 cols, 16 rows, 17 owner, 18 lease_ms.
// -> {'ok', rid, shared 0|1, job records} or {'full', queue depth}
inline constexpr const char* kSubmit = R"LUA(
local id, rid, key, now = ARGV[2], ARGV[3], ARGV[4], ARGV[5]
local shared = 0
local existing = redis.call('GET', P .. 'bykey:' .. key)
if existing then
  local st = redis.call('HMGET', rkey(existing), 'state', 'evicted')
  if (st[1] == 'queued' or st[1] == 'running' or st[1] == 'succeeded') and st[2] ~= '1' then
    rid = existing
    shared = 1
  end
end
if shared == 0 then
  local depth = redis.call('SCARD', P .. 'queued')
  if depth >= tonumber(ARGV[7]) then return {'full', depth} end
  redis.call('DEL', P .. 'bykey:' .. key)
  create_render(rid, key, now, ARGV[8], ARGV[9], ARGV[10], ARGV[11], ARGV[12], ARGV[13], ARGV[14], ARGV[15],
                ARGV[16], ARGV[17], ARGV[18], 1)
end
redis.call('HINCRBY', rkey(rid), 'refs', 1)
redis.call('HINCRBY', rkey(rid), 'records', 1)
redis.call('HSET', P .. 'job:' .. id, 'render', rid, 'created_ms', now, 'warnings', ARGV[6], 'shared', shared,
           'cancelled', 0, 'deleted', 0, 'version', 0)
redis.call('ZADD', P .. 'jobs', now, id)
redis.call('SADD', P .. 'jobsof:' .. rid, id)
return {'ok', rid, shared, redis.call('ZCARD', P .. 'jobs')}
)LUA";

// Re-creates an active render and its jobs after Redis lost its data.
// ARGV: 2 rid, 3 key, 4 now_ms, 5 scene, 6 dlc, 7 integrator, 8 width, 9 height, 10 tile w,
// 11 tile h, 12 cols, 13 rows, 14 owner, 15 lease_ms, 16 first version,
// 17 JSON [{"id": .., "fields": {..}}] of its jobs. -> 'restored' | 'exists' | 'cancelled'
inline constexpr const char* kRestore = R"LUA(
local rid = ARGV[2]
if redis.call('EXISTS', rkey(rid)) == 1 then return 'exists' end
local jobs = cjson.decode(ARGV[17])
local refs, records = 0, 0
for _, j in ipairs(jobs) do
  records = records + 1
  if j.fields.cancelled ~= '1' and j.fields.deleted ~= '1' then refs = refs + 1 end
end
if refs == 0 then return 'cancelled' end
create_render(rid, ARGV[3], ARGV[4], ARGV[5], ARGV[6], ARGV[7], ARGV[8], ARGV[9], ARGV[10], ARGV[11], ARGV[12],
              ARGV[13], ARGV[14], ARGV[15], ARGV[16])
redis.call('HSET', rkey(rid), 'refs', refs, 'records', records)
for _, j in ipairs(jobs) do
  local jk = P .. 'job:' .. j.id
  for f, v in pairs(j.fields) do redis.call('HSET', jk, f, v) end
  redis.call('HINCRBY', jk, 'version', 1)
  redis.call('ZADD', P .. 'jobs', tonumber(j.fields.created_ms or ARGV[4]), j.id)
  redis.call('SADD', P .. 'jobsof:' .. rid, j.id)
end
return 'restored'
)LUA";

// ARGV: 2 job id. -> {0} unknown | {1} gone (trimmed) | {2, job fields, render fields}
inline constexpr const char* kStatus = R"LUA(
local j = redis.call('HMGET', P .. 'job:' .. ARGV[2], 'render', 'created_ms', 'warnings', 'shared', 'cancelled',
                     'deleted', 'version', 'cancelled_ms')
if not j[1] then
  if redis.call('EXISTS', P .. 'gone:' .. ARGV[2]) == 1 then return {1} end
  return {0}
end
local r = redis.call('HMGET', rkey(j[1]), 'state', 'done', 'total', 'width', 'height', 'started_ms', 'finished_ms',
                     'render_ms', 'rays', 'err_type', 'err_title', 'err_detail', 'key', 'version', 'evicted',
                     'integrator', 'tw', 'th', 'cols', 'rows')
return {2, j, r}
)LUA";

// ARGV: 2 job id, 3 now_ms. -> 'missing' | 'gone' | 'over' | 'deleted' | 'cancelled'
inline constexpr const char* kCancel = R"LUA(
local jk = P .. 'job:' .. ARGV[2]
local f = redis.call('HMGET', jk, 'render', 'cancelled', 'deleted')
if not f[1] then return 'missing' end
local rid = f[1]
local r = rkey(rid)
local st = redis.call('HMGET', r, 'state', 'evicted')
if not st[1] or f[3] == '1' or (st[2] == '1' and f[2] ~= '1') then return 'gone' end
if f[2] == '1' or st[1] == 'failed' or st[1] == 'cancelled' then return 'over' end
if st[1] == 'succeeded' then
  redis.call('HSET', jk, 'deleted', 1)
  redis.call('HINCRBY', jk, 'version', 1)
  if redis.call('HINCRBY', r, 'refs', -1) <= 0 then evict(rid) end
  return 'deleted'
end
redis.call('HSET', jk, 'cancelled', 1, 'cancelled_ms', ARGV[3])
redis.call('HINCRBY', jk, 'version', 1)
if redis.call('HINCRBY', r, 'refs', -1) <= 0 then
  stop_render(rid, 'cancelled', '/problems/cancelled', 'Cancelled', 'the render was cancelled', ARGV[3])
end
return 'cancelled'
)LUA";

// A worker starts a tile. ARGV: 2 rid, 3 now_ms. -> the render's state (running when it may go on), or nil
inline constexpr const char* kTileBegin = R"LUA(
local r = rkey(ARGV[2])
local st = redis.call('HGET', r, 'state')
if st == 'queued' then
  redis.call('HSET', r, 'state', 'running', 'started_ms', ARGV[3])
  redis.call('HINCRBY', r, 'version', 1)
  redis.call('SREM', P .. 'queued', ARGV[2])
  st = 'running'
end
return st
)LUA";

// A worker hands a tile back. ARGV: 2 rid, 3 tile index, 4 float32 pixels, 5 8-bit pixels, 6 rays,
// 7 stream entry id, 8 measured ns per cost unit (folded into P calib, which sizes tiles).
// -> tiles done, or -1 when the tile was not counted (render over, or a duplicate)
inline constexpr const char* kTileDone = R"LUA(
local r = rkey(ARGV[2])
local done = -1
if redis.call('HGET', r, 'state') == 'running' then
  if redis.call('HSETNX', P .. 'tiles:' .. ARGV[2], ARGV[3], ARGV[4]) == 1 then
    redis.call('HSET', P .. 'ldr:' .. ARGV[2], ARGV[3], ARGV[5])
    done = redis.call('HINCRBY', r, 'done', 1)
    redis.call('HINCRBY', r, 'rays', ARGV[6])
    redis.call('HINCRBY', r, 'version', 1)
  end
end
redis.call('XACK', STREAM, GROUP, ARGV[7])
redis.call('XDEL', STREAM, ARGV[7])
local sample = tonumber(ARGV[8])
if sample and sample > 0 then
  local old = tonumber(redis.call('GET', P .. 'calib') or '') or sample
  redis.call('SET', P .. 'calib', tostring(old * 0.9 + sample * 0.1))
end
return done
)LUA";

// ARGV: 2 rid, 3 now_ms, 4 detail, 5 stream entry id to acknowledge or '', 6 problem type, 7 title.
// -> the state before
inline constexpr const char* kFail = R"LUA(
local st = redis.call('HGET', rkey(ARGV[2]), 'state')
if st == 'queued' or st == 'running' then
  stop_render(ARGV[2], 'failed', ARGV[6], ARGV[7], ARGV[4], ARGV[3])
end
if ARGV[5] ~= '' then
  redis.call('XACK', STREAM, GROUP, ARGV[5])
  redis.call('XDEL', STREAM, ARGV[5])
end
return st
)LUA";

// The assembler publishes the result: the PNG it encoded, and the float32
// tiles as they are, renamed (the HDR image is that hash: no copy moves).
// ARGV: 2 rid, 3 now_ms, 4 png, 5 result ttl ms, 6 bytes, 7 max results, 8 max bytes,
// 9 max age ms. -> {state, render_ms, rays}
inline constexpr const char* kFinish = R"LUA(
local rid = ARGV[2]
local r = rkey(rid)
local st = redis.call('HMGET', r, 'state', 'done', 'total', 'started_ms', 'rays')
if st[1] ~= 'running' or st[2] ~= st[3] then return {st[1] or 'missing', 0, 0} end
local now = tonumber(ARGV[3])
local ttl = tonumber(ARGV[5])
local render_ms = now - tonumber(st[4] or ARGV[3])
redis.call('HSET', r, 'state', 'succeeded', 'finished_ms', ARGV[3], 'render_ms', render_ms, 'bytes', ARGV[6])
redis.call('HDEL', r, 'scene')
redis.call('HINCRBY', r, 'version', 1)
redis.call('SREM', P .. 'active', rid)
redis.call('SREM', P .. 'queued', rid)
redis.call('SET', P .. 'result:' .. rid .. ':png', ARGV[4])
redis.call('RENAME', P .. 'tiles:' .. rid, P .. 'result:' .. rid .. ':hdr')
redis.call('DEL', P .. 'ldr:' .. rid, P .. 'tileids:' .. rid, P .. 'lease:' .. rid)
if ttl > 0 then
  redis.call('PEXPIRE', P .. 'result:' .. rid .. ':png', ttl)
  redis.call('PEXPIRE', P .. 'result:' .. rid .. ':hdr', ttl)
  redis.call('ZADD', P .. 'retained', now, rid)
  redis.call('INCRBY', P .. 'retained_bytes', ARGV[6])
  evict_over(now, tonumber(ARGV[7]), tonumber(ARGV[8]), tonumber(ARGV[9]))
else
  evict(rid)
end
return {'succeeded', render_ms, st[5] or 0}
)LUA";

// ARGV: 2 now_ms, 3 max results, 4 max bytes, 5 max age ms. -> results evicted
inline constexpr const char* kEvict = R"LUA(
return evict_over(tonumber(ARGV[2]), tonumber(ARGV[3]), tonumber(ARGV[4]), tonumber(ARGV[5]))
)LUA";

// Drops the oldest finished job records past the cap. ARGV: 2 max jobs, 3 gone marker ttl s. -> dropped
inline constexpr const char* kTrim = R"LUA(
local max = tonumber(ARGV[2])
local n = redis.call('ZCARD', P .. 'jobs')
if n <= max then return 0 end
local ids = redis.call('ZRANGE', P .. 'jobs', 0, n - max + 100)
local removed = 0
for _, id in ipairs(ids) do
  if n - removed <= max then break end
  local jk = P .. 'job:' .. id
  local j = redis.call('HMGET', jk, 'render', 'cancelled', 'deleted')
  local st, ev = nil, nil
  local terminal = true
  if j[1] then
    local rs = redis.call('HMGET', rkey(j[1]), 'state', 'evicted')
    st, ev = rs[1], rs[2]
    if j[2] ~= '1' and j[3] ~= '1' and ev ~= '1' and (st == 'queued' or st == 'running') then terminal = false end
  end
  if terminal then
    if j[1] then
      local r = rkey(j[1])
      if j[2] ~= '1' and j[3] ~= '1' and ev ~= '1' and st == 'succeeded' and
         redis.call('HINCRBY', r, 'refs', -1) <= 0 then
        evict(j[1])
      end
      if redis.call('HINCRBY', r, 'records', -1) <= 0 and st ~= 'queued' and st ~= 'running' then
        evict(j[1])
        redis.call('DEL', r, P .. 'jobsof:' .. j[1])
      else
        redis.call('SREM', P .. 'jobsof:' .. j[1], id)
      end
    end
    redis.call('DEL', jk, P .. 'diff:' .. id)
    redis.call('SET', P .. 'gone:' .. id, '1', 'EX', ARGV[3])
    redis.call('ZREM', P .. 'jobs', id)
    removed = removed + 1
  end
end
return removed
)LUA";

// Jobs by state across the cluster. -> {queued, running, succeeded, failed, cancelled, queue depth, retained bytes}
inline constexpr const char* kStats = R"LUA(
local ids = redis.call('ZRANGE', P .. 'jobs', 0, -1)
local c = {queued = 0, running = 0, succeeded = 0, failed = 0, cancelled = 0}
local states = {}
for _, id in ipairs(ids) do
  local j = redis.call('HMGET', P .. 'job:' .. id, 'render', 'cancelled', 'deleted')
  if j[1] and j[3] ~= '1' then
    if j[2] == '1' then
      c.cancelled = c.cancelled + 1
    else
      local s = states[j[1]]
      if s == nil then
        local r = redis.call('HMGET', rkey(j[1]), 'state', 'evicted')
        s = (r[1] and r[2] ~= '1') and r[1] or ''
        states[j[1]] = s
      end
      if c[s] then c[s] = c[s] + 1 end
    end
  end
end
return {c.queued, c.running, c.succeeded, c.failed, c.cancelled, redis.call('SCARD', P .. 'queued'),
        tonumber(redis.call('GET', P .. 'retained_bytes') or '0')}
)LUA";

// Keeps (or retakes, when it lapsed and the render is still active) a lease.
// ARGV: 2 rid, 3 owner, 4 lease_ms. -> 1 held, 0 lost to another process or render over, -1 no such render
inline constexpr const char* kRenew = R"LUA(
local l = P .. 'lease:' .. ARGV[2]
local cur = redis.call('GET', l)
if cur == ARGV[3] then
  redis.call('PEXPIRE', l, ARGV[4])
  return 1
end
if redis.call('EXISTS', rkey(ARGV[2])) == 0 then return -1 end
if not cur and redis.call('SISMEMBER', P .. 'active', ARGV[2]) == 1 then
  redis.call('SET', l, ARGV[3], 'PX', ARGV[4])
  return 1
end
return 0
)LUA";

// ARGV: 2 rid, 3 owner. -> 1 released
inline constexpr const char* kRelease = R"LUA(
if redis.call('GET', P .. 'lease:' .. ARGV[2]) == ARGV[3] then
  redis.call('DEL', P .. 'lease:' .. ARGV[2])
  return 1
end
return 0
)LUA";

}  // namespace rt::server::lua
