-- ARGV: 2 now_ms, 3 max results, 4 max bytes, 5 max age ms. -> results evicted
return evict_over(tonumber(ARGV[2]), tonumber(ARGV[3]), tonumber(ARGV[4]), tonumber(ARGV[5]))
