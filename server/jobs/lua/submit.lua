-- ARGV: 2 job id, 3 new render id, 4 key, 5 now_ms, 6 warnings JSON, 7 queue capacity,
-- 8 scene JSON, 9 render options (options_field: depth-limit colour, seed, samples), 10 integrator, 11 width, 12 height, 13 tile w, 14 tile h,
-- 15 cols, 16 rows, 17 owner, 18 lease_ms.
-- -> {'ok', rid, shared 0|1, job records} or {'full', queue depth}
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
