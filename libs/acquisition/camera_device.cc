#include "acquisition/camera_device.h"

#include <fmt/format.h>

#include "core/logging.h"
#include "core/options.h"

namespace stagecap {

const char* CameraStateName(CameraState s) {
  switch (s) {
    case CameraState::kAvailable:
      return "available";
    case CameraState::kOpened:
      return "opened";
    case CameraState::kConfigured:
      return "configured";
    case CameraState::kStreaming:
      return "streaming";
  }
  return "?";
}

const char* TriggerModeName(TriggerMode m) {
  switch (m) {
    case TriggerMode::kFreeRun:
      return "free_run";
    case TriggerMode::kSoftware:
      return "software";
    case TriggerMode::kHardware:
      return "hardware";
  }
  return "?";
}

std::optional<TriggerMode> ParseTriggerMode(const std::string& name) {
  if (name == "free_run") return TriggerMode::kFreeRun;
  if (name == "software") return TriggerMode::kSoftware;
  if (name == "hardware") return TriggerMode::kHardware;
  return std::nullopt;
}

bool StreamConfig::Check() const {
  STAGECAP_CHECK_OPTION_GT(width, 0);
  STAGECAP_CHECK_OPTION_GT(height, 0);
  STAGECAP_CHECK_OPTION_GE(offset_x, 0);
  STAGECAP_CHECK_OPTION_GE(offset_y, 0);
  STAGECAP_CHECK_OPTION_GT(fps, 0.0);
  STAGECAP_CHECK_OPTION_LE(fps, 1000.0);
  STAGECAP_CHECK_OPTION_GE(num_buffers, 2);
  STAGECAP_CHECK_OPTION_GT(loss_timeout_s, 0.0);
  if (trigger == TriggerMode::kHardware) STAGECAP_CHECK_OPTION(!trigger_line.empty());
  if (controls.exposure_us) STAGECAP_CHECK_OPTION_GT(*controls.exposure_us, 0.0);
  return true;
}

void CameraDevice::Fail(const std::string& message) const {
  throw CameraError(fmt::format("camera '{}': {}", name_, message));
}

void CameraDevice::RequireState(CameraState expected, const char* call) const {
  if (state_ != expected)
    Fail(fmt::format("{}() needs state {}, camera is {}", call, CameraStateName(expected),
                     CameraStateName(state_)));
}

void CameraDevice::Open() {
  RequireState(CameraState::kAvailable, "Open");
  lost_ = false;
  DoOpen();
  state_ = CameraState::kOpened;
}

void CameraDevice::Configure(const StreamConfig& config) {
  if (state_ != CameraState::kOpened && state_ != CameraState::kConfigured)
    Fail(fmt::format("Configure() needs state opened or configured, camera is {}",
                     CameraStateName(state_)));
  if (!config.Check()) {
    try {
      ThrowIfInvalid(config, "StreamConfig");
    } catch (const OptionsError& e) {
      Fail(e.what());
    }
  }
  DoConfigure(config);
  config_ = config;
  pool_ = std::make_unique<BufferPool>(config.num_buffers, config.width, config.height);
  state_ = CameraState::kConfigured;
}

void CameraDevice::Start(FrameCallback on_frame, LossCallback on_loss) {
  RequireState(CameraState::kConfigured, "Start");
  on_frame_ = std::move(on_frame);
  on_loss_ = std::move(on_loss);
  lost_ = false;
  DoStart();
  state_ = CameraState::kStreaming;
}

void CameraDevice::Stop() {
  RequireState(CameraState::kStreaming, "Stop");
  DoStop();
  state_ = CameraState::kConfigured;
}

void CameraDevice::Close() {
  if (state_ == CameraState::kAvailable) return;
  if (state_ == CameraState::kStreaming) {
    try {
      DoStop();
    } catch (const std::exception& e) {
      GetLogger("acquisition")->warn("camera '{}': stop while closing: {}", name_, e.what());
    }
  }
  DoClose();
  state_ = CameraState::kAvailable;
}

void CameraDevice::SetControls(const CameraControls& controls) {
  if (state_ != CameraState::kConfigured && state_ != CameraState::kStreaming)
    Fail(fmt::format("SetControls() needs state configured or streaming, camera is {}",
                     CameraStateName(state_)));
  DoSetControls(controls);
  if (controls.exposure_us) config_.controls.exposure_us = controls.exposure_us;
  if (controls.gain_db) config_.controls.gain_db = controls.gain_db;
  if (controls.fps) config_.fps = *controls.fps;
}

void CameraDevice::SoftwareTrigger() {
  RequireState(CameraState::kStreaming, "SoftwareTrigger");
  if (config_.trigger != TriggerMode::kSoftware)
    Fail(fmt::format("SoftwareTrigger() needs trigger mode software, camera is {}",
                     TriggerModeName(config_.trigger)));
  DoSoftwareTrigger();
}

void CameraDevice::DoSoftwareTrigger() { Fail("software trigger not supported by this backend"); }

void CameraDevice::Deliver(FramePtr frame) {
  if (frame->meta.status != CaptureStatus::kOk) incomplete_.fetch_add(1);
  delivered_.fetch_add(1);
  if (on_frame_) on_frame_(std::move(frame));
}

void CameraDevice::ReportLoss(const std::string& reason) {
  if (lost_.exchange(true)) return;
  losses_.fetch_add(1);
  GetLogger("acquisition")->warn("camera '{}': lost: {}", name_, reason);
  if (on_loss_) on_loss_(reason);
}

CameraStats CameraDevice::stats() const {
  CameraStats s;
  s.delivered = delivered_.load();
  s.dropped_no_buffer = dropped_.load();
  s.incomplete = incomplete_.load();
  s.losses = losses_.load();
  return s;
}

}  // namespace stagecap
