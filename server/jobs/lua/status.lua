-- ARGV: 2 job id. -> {0} unknown | {1} gone (trimmed) | {2, job fields, render fields}
local j = redis.call('HMGET', P .. 'job:' .. ARGV[2], 'render', 'created_ms', 'warnings', 'shared', 'cancelled',
                     'deleted', 'version', 'cancelled_ms', 'frozen_done', 'frozen_started_ms',
                     'frozen_render_version')
if not j[1] then
  if redis.call('EXISTS', P .. 'gone:' .. ARGV[2]) == 1 then return {1} end
  return {0}
end
local r = redis.call('HMGET', rkey(j[1]), 'state', 'done', 'total', 'width', 'height', 'started_ms', 'finished_ms',
                     'render_ms', 'rays', 'err_type', 'err_title', 'err_detail', 'key', 'version', 'evicted',
                     'integrator', 'tw', 'th', 'cols', 'rows', 'dlc')
return {2, j, r}
