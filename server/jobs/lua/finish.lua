-- The assembler publishes the result: the PNG it encoded, and the float32
-- tiles as they are, renamed (the HDR image is that hash: no copy moves).
-- ARGV: 2 rid, 3 now_ms, 4 png, 5 result ttl ms, 6 bytes, 7 max results, 8 max bytes,
-- 9 max age ms. -> {state, render_ms, rays}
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
