#pragma once
// CaptureNode: stagecapd with `role: capture` (docs/service.md
// "Scale-out"). It hosts the cameras the studio config's nodes.capture
// entry gives it:
//
//   its cameras (CameraGroup: acquisition, watchdog reconnect; a replay of
//   those views of a session)
//     -> per frameset: each view's 2D detection (in parallel), then a
//        ViewFrame per view to the fusion node (metadata, detections)
//     -> the frame is held (frame_buffer per camera) until the fusion node
//        asks for a later one
//   SegmentRequest (the fusion node's prior for one round)
//     -> ViewSegmenters on the held frames (the same code as the tracker's
//        own segmentation) -> a ViewSegment per view (ROI labels as PNG)
//
// Held frames are released when the fusion node asks for a later frame of
// the camera or has published its frameset, beyond frame_buffer oldest first,
// and after kHeldMaxAgeS (counted as expired). A consumer-paced replay is held
// back by its buffer pool (frame_buffer buffers), so nothing expires while the
// fusion node keeps asking, and every frame is segmented.
//
// Run() returns when *stop becomes true, or after a replay without loop has
// delivered its last frame and the fusion node has asked for nothing for
// kIdleAfterReplayS (exit_at_end). Detection follows
// pipeline.detection_budget_ms as in one process (a view over budget reuses
// its last detection, trusted less with its age). Errors: the constructor throws naming the
// file, camera or endpoint; a camera that fails is logged and retried.

#include <atomic>
#include <memory>

#include <nlohmann/json.hpp>

#include "pipeline/service_config.h"

namespace stagecap {

class CaptureNode {
 public:
  static constexpr double kIdleAfterReplayS = 3.0;
  // A held frame the fusion node has not asked for in this long is let go.
  static constexpr double kHeldMaxAgeS = 2.0;
  // config.role must be NodeRole::kCapture (SetNodeRole checked it).
  explicit CaptureNode(ServiceConfig config);
  ~CaptureNode();
  CaptureNode(const CaptureNode&) = delete;
  CaptureNode& operator=(const CaptureNode&) = delete;

  int Run(std::atomic<bool>& stop);  // the process exit code (0)
  nlohmann::json status() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagecap
