-- Drops the oldest finished job records past the cap. ARGV: 2 max jobs, 3 gone marker ttl s. -> dropped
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
