-- ARGV: 2 rid, 3 owner. -> 1 released
if redis.call('GET', P .. 'lease:' .. ARGV[2]) == ARGV[3] then
  redis.call('DEL', P .. 'lease:' .. ARGV[2])
  return 1
end
return 0
