#pragma once
// The camera interface of the acquisition layer, in the spirit of libcamera.
//
// States (a camera moves only along these edges; any other call throws
// CameraError naming the camera and both states):
//
//   available --Open--> opened --Configure--> configured --Start--> streaming
//        ^                 |  ^                  |  ^                  |
//        +------Close------+  +---Configure------+  +------Stop--------+
//   Close is allowed from every state (it stops first).
//
// Buffers: Configure allocates a BufferPool of StreamConfig::num_buffers
// frames; streaming fills them and hands each to the FrameCallback as a
// FramePtr. A frame arriving while every buffer is held downstream is
// dropped and counted (stats().dropped_no_buffer): acquisition never waits
// for its consumer (the replay backend in paced_by_consumer mode is the one
// exception, documented there).
//
// Threading: each streaming camera runs its own acquisition thread, which
// calls FrameCallback and LossCallback; callbacks must not block. The
// control methods (Open ... Close, SetControls, SoftwareTrigger) are called
// from one controlling thread. stats() and lost() may be read from any
// thread.
//
// Errors: runtime failures (device absent, format not supported, device
// lost) are CameraError exceptions whose message starts with the camera's
// name; a lost camera reports through LossCallback and lost(), and may be
// reopened (Close, Open, Configure, Start) by its owner (CameraGroup does).

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "acquisition/frame.h"

namespace stagecap {

class CameraError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class CameraState { kAvailable, kOpened, kConfigured, kStreaming };
const char* CameraStateName(CameraState s);

enum class TriggerMode { kFreeRun, kSoftware, kHardware };
const char* TriggerModeName(TriggerMode m);
std::optional<TriggerMode> ParseTriggerMode(const std::string& name);  // free_run|software|hardware

struct CameraInfo {
  std::string backend;  // "aravis", "v4l2", "replay"
  std::string id;       // backend's device id (Aravis id, /dev/videoN, session camera name)
  std::string serial;
  std::string vendor;
  std::string model;
  std::string protocol;  // Aravis: GigEVision, USB3Vision, Fake; V4L2: driver name
};

// Runtime controls; unset members are left as they are.
struct CameraControls {
  std::optional<double> exposure_us;
  std::optional<double> gain_db;
  std::optional<double> fps;
};

struct StreamConfig {
  int width = 640;   // pixels, the region of interest
  int height = 480;  // pixels
  int offset_x = 0;  // pixels, ROI origin on the sensor
  int offset_y = 0;
  PixelFormat pixel_format = PixelFormat::kMono8;
  double fps = 30;  // frame rate (free-run); the expected rate when triggered
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_line = "Line0";  // kHardware: the input line
  CameraControls controls;             // exposure/gain applied at Configure
  bool ptp = false;                    // enable PTP (IEEE 1588) timestamps where supported
  int num_buffers = 32;                // >= 2; pool size (>= 32 for high rates)
  // A streaming camera that delivers nothing for this long is reported lost.
  double loss_timeout_s = 1.0;

  bool Check() const;
};

struct CameraStats {
  std::int64_t delivered = 0;          // frames handed to the callback
  std::int64_t dropped_no_buffer = 0;  // frames lost because every buffer was in use
  std::int64_t incomplete = 0;         // frames delivered with a status other than ok
  std::int64_t losses = 0;             // times the device was lost
};

using FrameCallback = std::function<void(FramePtr)>;
using LossCallback = std::function<void(const std::string& reason)>;

class CameraDevice {
 public:
  // name: the studio's name for the camera (used in every message).
  explicit CameraDevice(std::string name) : name_(std::move(name)) {}
  virtual ~CameraDevice() = default;
  CameraDevice(const CameraDevice&) = delete;
  CameraDevice& operator=(const CameraDevice&) = delete;

  const std::string& name() const { return name_; }
  CameraState state() const { return state_; }
  // Valid after Open.
  const CameraInfo& info() const { return info_; }
  const StreamConfig& config() const { return config_; }

  void Open();
  void Configure(const StreamConfig& config);
  void Start(FrameCallback on_frame, LossCallback on_loss = {});
  void Stop();
  void Close();

  // In configured or streaming state; throws CameraError when a control is
  // not supported or out of range.
  void SetControls(const CameraControls& controls);
  // In streaming state with TriggerMode::kSoftware.
  void SoftwareTrigger();

  bool lost() const { return lost_.load(); }
  CameraStats stats() const;

 protected:
  virtual void DoOpen() = 0;  // fills info_
  virtual void DoConfigure(const StreamConfig& config) = 0;
  virtual void DoStart() = 0;  // starts the acquisition thread
  virtual void DoStop() = 0;   // joins it
  virtual void DoClose() = 0;
  virtual void DoSetControls(const CameraControls& controls) = 0;
  virtual void DoSoftwareTrigger();

  // For the acquisition thread.
  void Deliver(FramePtr frame);
  void CountDrop() { dropped_.fetch_add(1); }
  void ReportLoss(const std::string& reason);
  BufferPool& pool() { return *pool_; }
  [[noreturn]] void Fail(const std::string& message) const;

  CameraInfo info_;
  StreamConfig config_;

 private:
  void RequireState(CameraState expected, const char* call) const;

  std::string name_;
  CameraState state_ = CameraState::kAvailable;
  std::unique_ptr<BufferPool> pool_;
  FrameCallback on_frame_;
  LossCallback on_loss_;
  std::atomic<bool> lost_{false};
  std::atomic<std::int64_t> delivered_{0}, dropped_{0}, incomplete_{0}, losses_{0};
};

}  // namespace stagecap
