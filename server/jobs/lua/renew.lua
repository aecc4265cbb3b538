-- Keeps (or retakes, when it lapsed and the render is still active) a lease.
-- ARGV: 2 rid, 3 owner, 4 lease_ms. -> 1 held, 0 lost to another process or render over, -1 no such render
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
