-- wrk script of scripts/load.sh: a mix of scene submissions (POST /v1/jobs
-- with a small text scene in the body), status polls and PNG downloads of the
-- jobs each thread had accepted. Answers are counted by status; the ids of
-- accepted jobs go to $RT_LOAD_IDS so that load.sh can check that every one
-- of them reached a terminal state.

local threads = {}

function setup(thread)
  thread:set("tid", #threads + 1)
  table.insert(threads, thread)
end

function init(args)
  counter = 0
  ids = {}        -- accepted job ids, in order
  counts = {}     -- status code -> answers
  submitted = 0
end

-- A small Whitted scene. Half the submissions repeat one of 20 scenes (they
-- share a render, or its retained result); the others are new each time.
local function scene(tag)
  return "DIMENSIONS 32 24\nRAY_DEPTH 3\nBG_COLOR 0.5 0.5 " .. tag .. "\n" ..
         "AMBIENT_LIGHT 0.1 0.1 0.1\nCAMERA_POSITION 0 1 3\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\n" ..
         "CAMERA_FORWARD 0 0 -1\nCAMERA_FOV_X 1.2\nNEW_LIGHT\nLIGHT_DIRECTION 0.3 1 0.5\nLIGHT_INTENSITY 1 1 1\n" ..
         "NEW_PRIMITIVE\nELLIPSOID 1 1 1\nPOSITION 0 1 -1\nCOLOR 1 0.5 0.25\n" ..
         "NEW_PRIMITIVE\nELLIPSOID 0.5 0.5 0.5\nPOSITION 1.2 0.5 0\nDIELECTRIC\nIOR 1.5\n" ..
         "NEW_PRIMITIVE\nPLANE 0 1 0\nCOLOR 0.3 0.3 0.3\nMETALLIC\n"
end

local text = {["Content-Type"] = "text/plain"}

function request()
  counter = counter + 1
  local kind = counter % 3
  if kind == 0 or #ids == 0 then
    submitted = submitted + 1
    local tag
    if counter % 2 == 0 then
      tag = string.format("1.%03d", counter % 20)
    else
      tag = string.format("2.%d%06d", tid, counter)
    end
    return wrk.format("POST", "/v1/jobs", text, scene(tag))
  end
  -- Mostly recent jobs (still queued or running, or just done), sometimes
  -- older ones: within the last 4,000 of this thread, so that with two
  -- threads they are within the 10,000 job records the server keeps, or its
  -- 100,000 remembered ids of dropped ones (410), never forgotten (404).
  local i = #ids - math.random(0, math.min(#ids - 1, 50))
  if math.random() < 0.1 then i = #ids - math.random(0, math.min(#ids - 1, 4000)) end
  if kind == 1 then
    return wrk.format("GET", "/v1/jobs/" .. ids[i])
  end
  return wrk.format("GET", "/v1/jobs/" .. ids[i] .. "/image.png")
end

function response(status, headers, body)
  counts[status] = (counts[status] or 0) + 1
  if status == 202 then
    local id = string.match(body, '"id":"([%w_-]+)"')
    if id then table.insert(ids, id) end
  end
end

function done(summary, latency, requests)
  local total = {}
  local out = io.open(os.getenv("RT_LOAD_IDS") or "/dev/null", "w")
  local submissions = 0
  for _, t in ipairs(threads) do
    for code, n in pairs(t:get("counts")) do total[code] = (total[code] or 0) + n end
    for _, id in ipairs(t:get("ids")) do out:write(id, "\n") end
    submissions = submissions + t:get("submitted")
  end
  out:close()
  local c2, c202, c4, c409, c410, c429, c5 = 0, 0, 0, 0, 0, 0, 0
  for code, n in pairs(total) do
    if code == 202 then c202 = c202 + n end
    if code >= 200 and code < 300 then c2 = c2 + n
    elseif code == 409 then c409 = c409 + n
    elseif code == 410 then c410 = c410 + n
    elseif code == 429 then c429 = c429 + n
    elseif code >= 500 then c5 = c5 + n
    elseif code >= 400 then c4 = c4 + n end
  end
  local e = summary.errors
  local secs = summary.duration / 1e6
  -- One line load.sh reads; the rest is for people.
  io.write(string.format(
    "LOAD requests=%d seconds=%.1f rps=%.0f submissions=%d accepted=%d ok2xx=%d c409=%d c410=%d c429=%d other4xx=%d c5xx=%d " ..
    "connect_errors=%d read_errors=%d write_errors=%d timeouts=%d status_errors=%d " ..
    "p50_ms=%.2f p90_ms=%.2f p99_ms=%.2f max_ms=%.2f\n",
    summary.requests, secs, summary.requests / secs, submissions, c202, c2, c409, c410, c429, c4, c5,
    e.connect, e.read, e.write, e.timeout, e.status,
    latency:percentile(50) / 1000, latency:percentile(90) / 1000, latency:percentile(99) / 1000, latency.max / 1000))
end
