#pragma once
// FramesetRecorder: records the framesets the service receives into a
// session (docs/session_format.md) while tracking goes on — the daemon's
// start_recording / stop_recording.
//
// Push() hands the frameset's pooled handles to one writer thread per camera
// through a bounded queue (queue_capacity frames): it never blocks; a frame
// that finds its queue full is written as a `dropped` placeholder (counted),
// a missing/lost view as `missing`, an incomplete capture as `incomplete`.
// Frame numbers count the pushed framesets (0, 1, ...); timestamp_ns is the
// frameset's time minus the first one's. session.yaml is checkpointed every
// checkpoint_s with the frames every camera had written checkpoint_lag_s
// earlier (the encoder holds recent frames), so a crash leaves a session that
// opens. Stop() drains the queues, closes the videos and returns the count.
//
// Threading: Push and Stop from one thread.

#include <atomic>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include "acquisition/synchronizer.h"
#include "core/camera.h"
#include "io/session.h"

namespace stagecap {

struct FramesetRecorderOptions {
  int queue_capacity = 16;  // >= 1 frames per camera
  double checkpoint_s = 1.0;
  double checkpoint_lag_s = 2.0;
  bool Check() const;
};

struct FramesetRecorderStats {
  std::int64_t framesets = 0;
  std::vector<std::int64_t> written, dropped, missing;  // per camera
};

class FramesetRecorder {
 public:
  // Creates the session at `dir` (must not exist or be empty); throws
  // std::runtime_error naming the directory when it cannot.
  FramesetRecorder(const std::filesystem::path& dir, const SessionInfo& info,
                   const std::vector<Camera>& cameras, const FramesetRecorderOptions& options);
  ~FramesetRecorder();  // Stop()
  void Push(const SyncedFrameset& frameset);
  FramesetRecorderStats Stop();
  FramesetRecorderStats stats() const;
  const std::filesystem::path& dir() const { return dir_; }

 private:
  struct CameraWriter;
  void Checkpointer();
  std::filesystem::path dir_;
  FramesetRecorderOptions options_;
  double fps_;
  std::unique_ptr<SessionWriter> writer_;
  std::vector<std::unique_ptr<CameraWriter>> cameras_;
  std::atomic<std::int64_t> framesets_{0};  // pushed; read by the checkpointer and stats()
  TimestampNs first_ns_ = -1;
  std::atomic<bool> stop_{false};
  bool stopped_ = false;
  std::thread checkpointer_;
};

}  // namespace stagecap
