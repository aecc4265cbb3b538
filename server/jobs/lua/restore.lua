-- Re-creates an active render and its jobs after Redis lost its data.
-- ARGV: 2 rid, 3 key, 4 now_ms, 5 scene, 6 dlc, 7 integrator, 8 width, 9 height, 10 tile w,
-- 11 tile h, 12 cols, 13 rows, 14 owner, 15 lease_ms, 16 first version,
-- 17 JSON [{"id": .., "fields": {..}}] of its jobs. -> 'restored' | 'exists' | 'cancelled'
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
