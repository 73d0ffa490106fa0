#pragma once
// Recorder: writes a CameraGroup's framesets as a session
// (docs/session_format.md, the simulator's format) with one writer thread
// per camera.
//
// Recording starts, after warmup_s (clock-offset filters settle), with the
// first frameset holding every streaming camera (cameras open one after the
// other, so the first framesets are partial).
// Frame numbers are frameset numbers (0, 1, ...), shared by all cameras.
// Per camera, timestamp_ns is the view's common-clock time minus the first
// frameset's (never decreasing); a view the synchronizer marked missing/lost
// is written as a black placeholder with status `missing`, an incomplete
// capture as `incomplete`, and a frame the writer could not keep up with (its
// queue of writer_queue frames full) as `dropped` (counted). The frames stay
// pooled handles until written: memory is bounded by the pools and queues.
//
// Crash safety: every checkpoint_s, session.yaml is rewritten with the
// number of frames every camera had written checkpoint_lag_s earlier (the
// encoder and muxer hold the most recent frames in memory), so a kill -9
// leaves a session that SessionReader opens, up to that frame.
//
// Threading: Run blocks the calling thread until num_frames framesets were
// written or *stop becomes true.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "acquisition/camera_group.h"
#include "core/camera.h"
#include "io/session.h"

namespace stagecap {

struct RecorderOptions {
  std::int64_t num_frames = 300;  // framesets to record; <= 0: until *stop
  int writer_queue = 16;          // >= 1, frames per camera (keep below the pool size)
  double checkpoint_s = 1.0;      // > 0
  double checkpoint_lag_s = 2.0;  // >= 0
  double idle_timeout_s = 10;     // > 0: give up when no frameset arrives this long
  double warmup_s = 1.0;          // >= 0: framesets before this are not recorded (filters settle)
  bool Check() const;
};

struct RecordingStats {
  std::int64_t framesets = 0;
  std::int64_t complete = 0;
  std::vector<std::int64_t> written;         // per camera
  std::vector<std::int64_t> missing;         // placeholders for views not delivered
  std::vector<std::int64_t> writer_dropped;  // writer queue overflow
  std::vector<std::int64_t> camera_dropped;  // camera-side drops (no free buffer)
  std::int64_t sync_dropped = 0;             // framesets dropped by the synchronizer queue
  std::int64_t dropped_before_start = 0;     // queue drops while waiting for the first full set
  std::vector<std::int64_t> sync_late;       // per camera: frames the synchronizer got too late
  int max_writer_queue = 0;
  double elapsed_s = 0;
  long peak_rss_kb = 0;  // VmHWM of the process
  bool idle_timeout = false;
};

// Runs the group's framesets into a new session at `out`. The group must be
// started; cameras: the calibrated cameras, in the group's order and sizes.
RecordingStats RecordSession(CameraGroup& group, const std::filesystem::path& out,
                             const SessionInfo& info, const std::vector<Camera>& cameras,
                             const RecorderOptions& options,
                             const std::atomic<bool>* stop = nullptr);

// VmHWM / VmRSS of this process in kB (0 when /proc is unavailable).
long PeakRssKb();
long CurrentRssKb();

}  // namespace stagecap
