-- Jobs by state across the cluster. -> {queued, running, succeeded, failed, cancelled, queue depth, retained bytes}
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
