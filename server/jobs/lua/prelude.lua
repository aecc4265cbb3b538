-- The Lua scripts of the Redis job store (see redis_job_service.h for the key
-- layout), one per file, embedded by the build (server/CMakeLists.txt
-- generates redis_lua.h: lua::kPrelude, lua::kSubmit, ...). Each runs
-- atomically on the Redis server, so a state change and its bookkeeping (sets,
-- counters, the tile stream) never drift apart, and no two processes
-- interleave half-done updates. ARGV[1] is always the key prefix; the other
-- arguments are listed at the top of each script.
--
-- This file: shared helpers, prepended to every script.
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
