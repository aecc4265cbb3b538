-- ARGV: 2 rid, 3 now_ms, 4 detail, 5 stream entry id to acknowledge or '', 6 problem type, 7 title.
-- -> the state before
local st = redis.call('HGET', rkey(ARGV[2]), 'state')
if st == 'queued' or st == 'running' then
  stop_render(ARGV[2], 'failed', ARGV[6], ARGV[7], ARGV[4], ARGV[3])
end
if ARGV[5] ~= '' then
  redis.call('XACK', STREAM, GROUP, ARGV[5])
  redis.call('XDEL', STREAM, ARGV[5])
end
return st
