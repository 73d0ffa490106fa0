#pragma once
// CaptureService: stagecapd as a library (services/stagecapd/main.cc is a
// thin main over it; the benchmark and the tests run it in-process).
//
//   cameras (CameraGroup: one acquisition thread each, watchdog reconnect)
//     -> Synchronizer (bounded frameset queue)
//     -> run loop: tee to the recorder (when recording), Submit to the
//        CapturePipeline (oneTBB flow graph; drops whole framesets when
//        behind, counted)
//     -> sink: output smoothing (PoseFilter; one frame of look-ahead by
//        default), SkeletonPublisher (ZeroMQ PUB), VMC (OSC/UDP) when
//        publish.vmc is set
//   plus the ControlServer (REP, control.h) and a periodic status log
//   (per camera fps / drops / state, per stage ms, end-to-end latency
//   p50/p99, dropped framesets), rate-limited warnings for drops.
//
// Run() returns when *stop becomes true (SIGINT / SIGTERM / "shutdown"), or
// when a replay without loop has delivered its last frameset (exit_at_end).
// Shutdown order: stop taking framesets, finish those in flight (every
// accepted frameset is published), stop the cameras, flush the recording.
//
// Errors: the constructor throws (ConfigError / std::runtime_error naming
// the file, camera, endpoint) for anything that prevents starting; a camera
// that fails to start or drops out is logged and retried, the others go on.

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/joint_detector.h"
#include "pipeline/node_link.h"
#include "pipeline/service_config.h"

namespace stagecap {

struct LatencySummary {
  std::int64_t count = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0;
};

struct ServiceStatus {
  double uptime_s = 0;
  std::int64_t framesets = 0;  // received from the synchronizer
  std::int64_t published = 0;  // skeleton messages sent
  std::int64_t vmc_sent = 0, vmc_errors = 0;  // VMC bundles (publish.vmc)
  std::int64_t dropped = 0;    // framesets dropped by the pipeline (behind)
  std::int64_t searching = 0;  // messages without a pose
  std::int64_t sync_incomplete = 0, sync_dropped = 0, sync_late = 0;
  std::vector<GroupCameraState> cameras;
  std::vector<CameraSyncStats> camera_sync;  // per camera, the synchronizer's counts
  LatencySummary latency;  // capture -> publish, all messages so far
  double mean_tracker_ms = 0, mean_detection_ms = 0, mean_segmentation_ms = 0,
         mean_image_sog_ms = 0, mean_optimisation_ms = 0;
  // In-process detectors: runs over all views, view-frames that took an older
  // detection, and the mean age (frames) of the detections the tracker got.
  std::int64_t detector_runs = 0, detections_reused = 0;
  double mean_detection_age_frames = 0;
  bool recording = false;
  std::string recording_dir;
  double cpu_s = 0;  // process user + system CPU time
  // When the cameras had started (opening them includes a replay's preload):
  // seconds after Run began, and the process CPU time (s) then; 0 before.
  double streaming_after_s = 0, cpu_at_streaming_s = 0;
  std::string role = "single";        // NodeRoleName
  std::vector<NodeLinkStatus> nodes;  // role fusion: every capture node
  nlohmann::json ToJson() const;
};

// The detector of studio camera `view` that config.detections asks for
// (session files, BlazePose); null for none and for external detections
// (one shared socket, CaptureService's own). Throws naming the model or file.
std::unique_ptr<JointDetector> MakeConfiguredDetector(const ServiceConfig& config,
                                                      const std::vector<Camera>& cameras, int view);

// The frame number a frameset is published with: a replay's session frame
// (its first view's frame id modulo the session's replay_frames frames, > 0),
// else the synchronizer's sequence.
std::int64_t FramesetFrame(const SyncedFrameset& fs, std::int64_t replay_frames);

class CaptureService {
 public:
  explicit CaptureService(ServiceConfig config);
  ~CaptureService();
  CaptureService(const CaptureService&) = delete;
  CaptureService& operator=(const CaptureService&) = delete;

  // Returns the process exit code: 0 clean stop or end of replay; 3 when no
  // camera ever delivered (replay) — see services/stagecapd/main.cc.
  int Run(std::atomic<bool>& stop);
  ServiceStatus status() const;
  std::string publish_endpoint() const;
  std::string control_endpoint() const;
  int monitor_port() const;  // the web monitor's TCP port, 0 without one

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagecap
