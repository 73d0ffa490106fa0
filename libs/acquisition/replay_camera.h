#pragma once
// Replay backend: one camera of a recorded session (docs/session_format.md)
// played back as a live camera.
//
// Pacing: kRecorded delivers frame k at start + (timestamp_k - timestamp_0)
// / speed (host clock), dropping like a live camera when every buffer is
// held downstream; kConsumer delivers as fast as the consumer releases
// buffers (the acquisition thread waits for a free buffer: the one
// documented exception to "never wait for the consumer"). With loop, the
// session restarts after its last frame, with timestamps and frame ids
// continuing to increase. Frames recorded as missing are not delivered (the
// synchronizer marks them); incomplete/dropped ones are delivered with
// CaptureStatus::kIncomplete.
//
// Metadata: frame_id = frame number (+ loops x num_frames), device timestamp
// = recorded timestamp (+ loops x session duration), host timestamp = time
// of delivery. StreamConfig width/height must match the recorded size; the
// pixel format is ignored (sessions hold BGR). Each ReplayCamera opens its
// own SessionReader, so cameras of one session stream independently.

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "acquisition/camera_device.h"

namespace stagecap {

class SessionReader;

enum class ReplayPacing { kRecorded, kConsumer };

// Cameras of one session that start together: each camera's first frame
// waits (at most timeout_s, so a camera that fails to start holds nobody up
// for long) until `expected` cameras have started, so the first frames of all
// cameras land in the same framesets, whatever the time each takes to open.
struct ReplayStartGate {
  std::atomic<int> started{0};
  int expected = 1;
  double timeout_s = 30.0;  // opening a session under load can take seconds
};

struct ReplayOptions {
  ReplayPacing pacing = ReplayPacing::kRecorded;
  // kRecorded: cameras sharing an epoch replay on one timeline (the first to
  // start sets it to its start time + epoch_delay_s), so the cameras of a
  // session stay in step however long each takes to open. Null: own timeline.
  // Set by its owner (non-zero), it may be moved later: a camera waiting for
  // a frame follows it (a capture node holds its replay with an epoch far
  // ahead until the fusion node gives the common one).
  std::shared_ptr<std::atomic<TimestampNs>> epoch;
  double epoch_delay_s = 0.2;
  // kRecorded: a frame more than two periods past its due time is skipped, as
  // a live camera has no past frames to give (a capture node that joins a
  // timeline that started before it, docs/service.md "Scale-out"). Off: late
  // frames are delivered at once, catching up.
  bool skip_late = false;
  std::shared_ptr<ReplayStartGate> gate;  // null: start at once
  bool loop = false;
  double speed = 1.0;  // > 0, kRecorded only
  // Decode every frame when the camera opens and deliver from memory: a
  // live camera hands over a finished buffer, so with preload a replay
  // measures the pipeline, not the session's video decoder (4 huffyuv VGA
  // streams at 30 fps take about 0.7 of 2 cores). Costs width x height x 3
  // bytes per frame; a session above preload_max_mb per camera fails to open.
  bool preload = false;
  double preload_max_mb = 2048;  // > 0
  bool Check() const;
};

class ReplayCamera : public CameraDevice {
 public:
  // session_camera: the camera's name in the session ("" = the studio name).
  ReplayCamera(std::string name, std::filesystem::path session_dir, std::string session_camera,
               ReplayOptions options = {});
  ~ReplayCamera() override;

  // True once a non-looping replay has delivered its last frame.
  bool finished() const { return finished_.load(); }

 protected:
  void DoOpen() override;
  void DoConfigure(const StreamConfig& config) override;
  void DoStart() override;
  void DoStop() override;
  void DoClose() override;
  void DoSetControls(const CameraControls& controls) override;

 private:
  void Run();

  std::filesystem::path session_dir_;
  std::string session_camera_;
  ReplayOptions options_;
  std::unique_ptr<SessionReader> reader_;
  std::vector<cv::Mat> preloaded_;  // per frame (empty: missing), with options_.preload
  int index_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false}, finished_{false};
};

}  // namespace stagecap
