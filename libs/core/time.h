#pragma once
// Time: every timestamp in stagecap is an int64 count of nanoseconds
// (`timestamp_ns`). Capture timestamps come from the camera or the host's
// monotonic clock (CLOCK_MONOTONIC, never wall time, which can jump); session
// timestamps count from the session start.

#include <chrono>
#include <cmath>
#include <cstdint>

namespace stagecap {

using TimestampNs = std::int64_t;

inline constexpr TimestampNs kNsPerSecond = 1'000'000'000;

// Host monotonic clock, ns since an arbitrary epoch.
inline TimestampNs MonotonicNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

inline double NsToSeconds(TimestampNs ns) { return static_cast<double>(ns) * 1e-9; }

// Rounds to the nearest nanosecond.
inline TimestampNs SecondsToNs(double seconds) {
  return static_cast<TimestampNs>(std::llround(seconds * 1e9));
}

// Nominal timestamp of frame `frame` (0-based) at `fps`, rounded to the
// nearest ns without accumulating error over long sessions.
inline TimestampNs FrameTimestampNs(std::int64_t frame, double fps) {
  return static_cast<TimestampNs>(std::llround(static_cast<double>(frame) * 1e9 / fps));
}

}  // namespace stagecap
