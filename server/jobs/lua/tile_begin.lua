-- A worker starts a tile. ARGV: 2 rid, 3 now_ms. -> the render's state (running when it may go on), or nil
local r = rkey(ARGV[2])
local st = redis.call('HGET', r, 'state')
if st == 'queued' then
  redis.call('HSET', r, 'state', 'running', 'started_ms', ARGV[3])
  redis.call('HINCRBY', r, 'version', 1)
  redis.call('SREM', P .. 'queued', ARGV[2])
  st = 'running'
end
return st
