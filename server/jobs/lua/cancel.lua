-- ARGV: 2 job id, 3 now_ms. -> 'missing' | 'gone' | 'over' | 'deleted' | 'cancelled'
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
-- The job's status from now on is the one it had at this moment: the render
-- may go on for the other jobs sharing it (frozen_* fields, read by status.lua).
local at = redis.call('HMGET', r, 'done', 'started_ms', 'version')
redis.call('HSET', jk, 'cancelled', 1, 'cancelled_ms', ARGV[3], 'frozen_done', at[1] or 0,
           'frozen_render_version', at[3] or 0)
if at[2] then redis.call('HSET', jk, 'frozen_started_ms', at[2]) end
redis.call('HINCRBY', jk, 'version', 1)
if redis.call('HINCRBY', r, 'refs', -1) <= 0 then
  stop_render(rid, 'cancelled', '/problems/cancelled', 'Cancelled', 'the render was cancelled', ARGV[3])
end
return 'cancelled'
