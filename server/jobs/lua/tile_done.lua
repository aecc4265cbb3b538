-- A worker hands a tile back. ARGV: 2 rid, 3 tile index, 4 float32 pixels, 5 8-bit pixels, 6 rays,
-- 7 stream entry id, 8 measured ns per cost unit (folded into P calib, which sizes tiles).
-- -> tiles done, or -1 when the tile was not counted (render over, or a duplicate)
local r = rkey(ARGV[2])
local done = -1
if redis.call('HGET', r, 'state') == 'running' then
  if redis.call('HSETNX', P .. 'tiles:' .. ARGV[2], ARGV[3], ARGV[4]) == 1 then
    redis.call('HSET', P .. 'ldr:' .. ARGV[2], ARGV[3], ARGV[5])
    done = redis.call('HINCRBY', r, 'done', 1)
    redis.call('HINCRBY', r, 'rays', ARGV[6])
    redis.call('HINCRBY', r, 'version', 1)
  end
end
redis.call('XACK', STREAM, GROUP, ARGV[7])
redis.call('XDEL', STREAM, ARGV[7])
local sample = tonumber(ARGV[8])
if sample and sample > 0 then
  local old = tonumber(redis.call('GET', P .. 'calib') or '') or sample
  redis.call('SET', P .. 'calib', tostring(old * 0.9 + sample * 0.1))
end
return done
