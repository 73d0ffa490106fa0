#pragma once
// Synchronizer: groups per-camera frames into framesets (one view per camera).
//
// Input: frames pushed by the cameras' acquisition threads (Push never
// blocks on the consumer). Each frame is placed on a common clock:
//  - device timestamps are mapped to the host clock with a per-camera offset,
//    the minimum of (host_timestamp_ns - device_timestamp_ns) over the last
//    offset_window frames (transport latency only ever adds, so the minimum is
//    the best one-way estimate; the sliding window tracks drift). Cameras
//    without device timestamps (0) use host_timestamp_ns. With
//    estimate_clock_offsets = false the device clocks are taken as common
//    (PTP-synchronized cameras).
// Frames are then placed on a common slot grid of the nominal period, from
// an epoch (the first frame's common time):
//  - SyncPolicy::kTimestamp (free-running): x = (t - epoch) / period; each
//    camera has a tracked phase phi (its exposures' offset from the grid, in
//    periods, smoothed over frames) and a frame goes to slot round(x - phi).
//    Tracking the phase per camera means the cameras' relative phases do not
//    matter (free-running cameras are never in phase): a frame only has to
//    stay within tolerance of its own camera's rhythm, and a frame further off
//    than tolerance_periods is still placed in the nearest slot but counted as
//    off_grid; a frame carrying the camera's next frame id (last + 1) that is
//    within a period of the camera's next slot takes that slot (a timestamp
//    that came late does not split the camera from its frameset). Phases are kept within half a period of the group's mean, so a
//    camera running slightly fast or slow slips one slot (one missing view)
//    when it has drifted half a period, instead of splitting framesets.
//  - SyncPolicy::kFrameId (hardware-triggered cameras): slot = the camera's
//    anchor slot + (frame_id - anchor_id), the anchor being the camera's first
//    frame after (re)activation or a frame-id reset (16-bit GigE Vision block
//    ids wrapping 65535 -> 1 are unwrapped, not reset); matching is then by
//    frame id, immune to timestamp jitter after the anchor (the anchor frame
//    itself must be within half a period of its slot, as the first frames after
//    arming the trigger are). With shared_frame_ids the ids are one numbering
//    for all cameras (the cameras of a replayed session): a camera's anchor is
//    then the slot the group's first frame gave that id, so a camera whose
//    first frame comes after its frameset was emitted loses that frame (late)
//    instead of running one slot behind the others for the rest of the stream.
// All frames of one slot form a frameset.
//
// Output, strictly in time order: the oldest pending frameset is emitted when
// every active camera has a view in it; or, incomplete, when every camera it
// lacks has since delivered a later frame (a drop), when deadline_periods have
// passed (host time) since it opened, or when more than max_pending framesets
// are open. Views that are absent are null with ViewStatus::kMissing (no frame
// in time) or kLost (the camera is marked inactive, SetCameraActive, or has not
// delivered its first frame since it (re)joined at a later slot). A frame
// arriving after its frameset was emitted is dropped and counted as late.
// Emitted framesets wait in a queue of queue_capacity; when it is full the
// oldest is dropped (counted as dropped_overload).
//
// Threading: Push, SetCameraActive, Poll and stats from any thread; Pop from
// one consumer thread. All state is under one mutex held for O(pending) work.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <vector>

#include "acquisition/frame.h"
#include "core/time.h"

namespace stagecap {

enum class SyncPolicy { kTimestamp, kFrameId };
const char* SyncPolicyName(SyncPolicy p);
std::optional<SyncPolicy> ParseSyncPolicy(const std::string& name);  // timestamp|frame_id

struct SynchronizerOptions {
  SyncPolicy policy = SyncPolicy::kTimestamp;
  double fps = 30;                     // nominal frame rate of all cameras
  double tolerance_periods = 0.5;      // in (0, 1]: jitter allowed around a camera's phase, periods
  double deadline_periods = 8;         // > 0: how long a frameset waits for late views (only
                                       // costs latency while a view is actually missing)
  int max_pending = 16;                // >= 1 open framesets
  int queue_capacity = 8;              // >= 1 emitted framesets waiting for Pop
  bool estimate_clock_offsets = true;  // false: device clocks are already common (PTP)
  int offset_window = 64;              // >= 1 frames in the sliding-minimum offset filter
  bool shared_frame_ids = false;       // kFrameId: all cameras number an exposure alike

  bool Check() const;
  TimestampNs period_ns() const { return static_cast<TimestampNs>(1e9 / fps); }
};

enum class ViewStatus { kPresent, kMissing, kLost };
const char* ViewStatusName(ViewStatus s);

struct SyncedFrameset {
  std::int64_t sequence = 0;       // 0, 1, ... in emission order (dropped ones included)
  TimestampNs timestamp_ns = 0;    // common-clock time of the frameset (its first view)
  std::vector<FramePtr> views;     // one per camera; null when not present
  std::vector<ViewStatus> status;  // one per camera
  std::vector<TimestampNs> common_timestamp_ns;  // per view, 0 when absent
  TimestampNs emitted_host_ns = 0;               // host time the frameset was completed/given up

  int num_present() const;
  bool complete() const { return num_present() == static_cast<int>(views.size()); }
};

struct CameraSyncStats {
  std::int64_t frames_in = 0;
  std::int64_t late = 0;      // arrived after their frameset was emitted
  std::int64_t off_grid = 0;  // further than tolerance from the camera\'s phase
  // Slots between two consecutive frames of the camera while it was active:
  // exposures it delivered no frame for (it dropped them, or a software
  // camera skipped a period), so its views there are missing.
  std::int64_t skipped = 0;
  double phase_periods = 0;   // tracked phase relative to the grid
  TimestampNs offset_ns = 0;  // current host - device offset estimate
  double drift_ppm = 0;       // offset change rate since (re)activation
  bool active = true;
};

struct SynchronizerStats {
  std::int64_t emitted = 0;  // framesets handed to the queue
  std::int64_t complete = 0;
  std::int64_t incomplete = 0;
  std::int64_t dropped_overload = 0;  // dropped from a full queue (oldest first)
  std::int64_t popped = 0;
  std::vector<CameraSyncStats> cameras;
};

class Synchronizer {
 public:
  using Clock = std::function<TimestampNs()>;
  // clock: host time for deadlines (tests inject one); empty = MonotonicNowNs.
  Synchronizer(int num_cameras, const SynchronizerOptions& options, Clock clock = {});

  // frame->meta.camera in [0, num_cameras).
  void Push(FramePtr frame);
  // An inactive camera is not waited for; its views are kLost. Reactivation
  // resets its clock-offset estimate and frame-id anchor; a frame pushed by an
  // inactive camera reactivates it (cameras stream before their owner can
  // mark them), and a (re)joining camera's first frame goes to a frameset not
  // yet emitted.
  void SetCameraActive(int camera, bool active);
  // Emits framesets whose deadline passed.
  void Poll();
  // Emits every pending frameset (end of stream).
  void Flush();
  // Waits up to timeout_ns for a frameset (checking deadlines meanwhile).
  std::optional<SyncedFrameset> Pop(TimestampNs timeout_ns);
  // Wakes Pop; after Close, Pop returns what is queued, then nullopt at once.
  void Close();

  SynchronizerStats stats() const;
  int num_cameras() const { return num_cameras_; }

 private:
  struct Pending {
    std::int64_t slot = 0;
    TimestampNs ref_ns = 0;
    TimestampNs deadline_host_ns = 0;
    std::vector<FramePtr> views;
    std::vector<TimestampNs> times;
  };
  struct CameraState {
    bool active = true;
    // Sliding minimum of (host - device): (sample index, value), values increasing.
    std::deque<std::pair<std::int64_t, TimestampNs>> window;
    std::int64_t samples = 0;
    TimestampNs first_offset_ns = 0, first_host_ns = 0;
    TimestampNs offset_ns = 0;
    double drift_ppm = 0;
    bool anchored = false;
    std::int64_t anchor_id = 0, last_id = 0, last_raw_id = 0, id_wraps = 0;
    TimestampNs anchor_ns = 0;
    bool has_phase = false;
    double phase = 0;  // periods
    bool has_last = false;
    std::int64_t last_slot = 0, last_frame_id = 0;
    std::int64_t anchor_slot = 0;
    std::int64_t join_slot = 0;  // first slot after (re)activation
    std::int64_t frames_in = 0, late = 0, off_grid = 0, skipped = 0;
  };

  TimestampNs CommonTimeLocked(CameraState& cam, const FrameMetadata& meta);
  std::int64_t SlotLocked(int camera, TimestampNs t, const FrameMetadata& meta);
  double MeanPhaseLocked(int except) const;
  void EmitReadyLocked(TimestampNs now, bool flush);
  void EmitHeadLocked(TimestampNs now);
  bool HeadReadyLocked(TimestampNs now) const;
  void ResetCameraLocked(CameraState& cam);

  const int num_cameras_;
  const SynchronizerOptions options_;
  const Clock clock_;
  const bool real_clock_;
  const TimestampNs period_ns_, deadline_ns_;

  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::vector<CameraState> cameras_;
  std::deque<Pending> pending_;  // sorted by slot
  bool has_epoch_ = false;
  TimestampNs epoch_ns_ = 0;
  std::int64_t last_emitted_slot_ = 0;
  // shared_frame_ids: the slot of frame id group_anchor_id_ (the group's first anchor).
  bool has_group_anchor_ = false;
  std::int64_t group_anchor_id_ = 0, group_anchor_slot_ = 0;
  std::deque<SyncedFrameset> queue_;
  bool has_emitted_ = false;
  std::int64_t sequence_ = 0;
  SynchronizerStats stats_;
  bool closed_ = false;
};

}  // namespace stagecap
