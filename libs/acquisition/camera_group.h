#pragma once
// CameraGroup: a studio's cameras streaming into one Synchronizer, with
// per-camera fault isolation and reconnection.
//
// Start opens and configures every camera, then starts them all (so the
// first frames of all come close together); a camera that fails
// (unknown id, unsupported format, unreachable) is reported in the returned
// errors (each message names the camera) and the others start anyway. Its
// views are marked lost in the framesets. A watchdog thread retries failed
// and lost cameras every reconnect_interval_s (Close, Open, Configure, Start)
// and reactivates them in the synchronizer when they stream again; a camera
// that drops out never stops the others.
//
// Frames are pushed to the synchronizer on the cameras' acquisition threads
// (frame->meta.camera is set to the camera's index); consumers Pop framesets
// from sync(). Threading: Start and Stop from one thread; sync(), status()
// from any.

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "acquisition/camera_device.h"
#include "acquisition/synchronizer.h"

namespace stagecap {

struct GroupCamera {
  std::unique_ptr<CameraDevice> device;
  StreamConfig config;
};

struct CameraGroupOptions {
  SynchronizerOptions sync;
  double reconnect_interval_s = 1.0;  // > 0
  bool reconnect = true;              // retry failed and lost cameras
  bool Check() const;
};

enum class GroupCameraStatus { kStreaming, kFailed, kLost, kStopped };
const char* GroupCameraStatusName(GroupCameraStatus s);

struct GroupCameraState {
  std::string name;
  GroupCameraStatus status = GroupCameraStatus::kStopped;
  std::string last_error;
  int reconnects = 0;  // successful restarts after a failure or loss
  CameraStats stats;
};

class CameraGroup {
 public:
  CameraGroup(std::vector<GroupCamera> cameras, const CameraGroupOptions& options);
  ~CameraGroup();
  CameraGroup(const CameraGroup&) = delete;
  CameraGroup& operator=(const CameraGroup&) = delete;

  // Returns one message per camera that did not start.
  std::vector<std::string> Start();
  void Stop();  // idempotent; stops the watchdog, then the cameras

  Synchronizer& sync() { return *sync_; }
  int num_cameras() const { return static_cast<int>(cameras_.size()); }
  CameraDevice& camera(int i) { return *cameras_[i].device; }
  std::vector<GroupCameraState> status() const;

 private:
  struct Slot;
  bool TryStart(int i);   // TryOpen, then TryStream; true when streaming
  bool TryOpen(int i);    // Close, Open, Configure
  bool TryStream(int i);  // Start; marks the camera streaming
  void Failed(int i, const std::string& error, TimestampNs t0);  // closes, records, logs
  void Watchdog();

  std::vector<GroupCamera> cameras_;
  CameraGroupOptions options_;
  std::unique_ptr<Synchronizer> sync_;
  std::vector<std::unique_ptr<Slot>> slots_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread watchdog_;
};

}  // namespace stagecap
