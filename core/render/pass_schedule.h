#pragma once
// The passes of a progressive render: cumulative samples per pixel after
// each pass, 1, 4, 16, 64, ... (x4 a pass, so each pass costs about three
// times all before it and the schedule adds a few passes, not a
// thread barrier per sample), the last entry always `samples`.

#include <vector>

namespace rt {

// Strictly increasing, first 1, last max(1, samples).
[[nodiscard]] std::vector<int> pass_schedule(int samples);

}  // namespace rt
