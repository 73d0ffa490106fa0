#include "acquisition/camera_group.h"

#include <chrono>

#include "core/logging.h"
#include "core/options.h"
#include "core/time.h"

namespace stagecap {

bool CameraGroupOptions::Check() const {
  STAGECAP_CHECK_OPTION(sync.Check());
  STAGECAP_CHECK_OPTION_GT(reconnect_interval_s, 0.0);
  return true;
}

const char* GroupCameraStatusName(GroupCameraStatus s) {
  switch (s) {
    case GroupCameraStatus::kStreaming:
      return "streaming";
    case GroupCameraStatus::kFailed:
      return "failed";
    case GroupCameraStatus::kLost:
      return "lost";
    case GroupCameraStatus::kStopped:
      return "stopped";
  }
  return "?";
}

struct CameraGroup::Slot {
  std::atomic<bool> lost{false};
  GroupCameraStatus status = GroupCameraStatus::kStopped;  // under mutex_
  std::string last_error;
  int reconnects = 0;
  bool ever_started = false;
};

CameraGroup::CameraGroup(std::vector<GroupCamera> cameras, const CameraGroupOptions& options)
    : cameras_(std::move(cameras)), options_(options) {
  ThrowIfInvalid(options, "CameraGroupOptions");
  sync_ = std::make_unique<Synchronizer>(static_cast<int>(cameras_.size()), options.sync);
  for (std::size_t i = 0; i < cameras_.size(); ++i) slots_.push_back(std::make_unique<Slot>());
}

CameraGroup::~CameraGroup() { Stop(); }

bool CameraGroup::TryStart(int i) { return TryOpen(i) && TryStream(i); }

bool CameraGroup::TryOpen(int i) {
  CameraDevice& dev = *cameras_[i].device;
  const TimestampNs t0 = MonotonicNowNs();
  try {
    dev.Close();
    const TimestampNs t1 = MonotonicNowNs();
    dev.Open();
    GetLogger("acquisition")
        ->debug("camera '{}': (re)start: close {:.0f} ms, open {:.0f} ms", dev.name(),
                (t1 - t0) * 1e-6, (MonotonicNowNs() - t1) * 1e-6);
    dev.Configure(cameras_[i].config);
  } catch (const std::exception& e) {
    Failed(i, e.what(), t0);
    return false;
  }
  return true;
}

bool CameraGroup::TryStream(int i) {
  CameraDevice& dev = *cameras_[i].device;
  Slot& slot = *slots_[i];
  const TimestampNs t0 = MonotonicNowNs();
  try {
    slot.lost = false;
    dev.Start(
        [this, i](FramePtr frame) {
          frame->meta.camera = i;
          sync_->Push(std::move(frame));
        },
        [this, i](const std::string&) {
          slots_[i]->lost = true;
          sync_->SetCameraActive(i, false);
          wake_.notify_all();
        });
  } catch (const std::exception& e) {
    Failed(i, e.what(), t0);
    return false;
  }
  sync_->SetCameraActive(i, true);
  std::lock_guard lock(mutex_);
  if (slot.ever_started) {
    ++slot.reconnects;
    GetLogger("acquisition")->info("camera '{}': streaming again", dev.name());
  }
  slot.ever_started = true;
  slot.status = GroupCameraStatus::kStreaming;
  slot.last_error.clear();
  return true;
}

void CameraGroup::Failed(int i, const std::string& error, TimestampNs t0) {
  try {
    cameras_[i].device->Close();
  } catch (const std::exception&) {
  }
  Slot& slot = *slots_[i];
  std::lock_guard lock(mutex_);
  const bool repeated = slot.last_error == error;
  slot.last_error = error;
  if (slot.status != GroupCameraStatus::kLost) slot.status = GroupCameraStatus::kFailed;
  if (!repeated)
    GetLogger("acquisition")->error("{}", error);
  else
    GetLogger("acquisition")->debug("{} (again, {:.0f} ms)", error, (MonotonicNowNs() - t0) * 1e-6);
}

std::vector<std::string> CameraGroup::Start() {
  std::vector<std::string> errors;
  // Cameras not streaming yet are not waited for.
  for (int i = 0; i < num_cameras(); ++i) sync_->SetCameraActive(i, false);
  {
    std::lock_guard lock(mutex_);
    stopping_ = false;
  }
  // Every camera opened and configured first, then all started: a slow one
  // to open (a GigE camera's discovery takes about a second) must not keep
  // the consumer from popping while the others already stream (the
  // synchronizer's queue overflowed at every start-up).
  std::vector<bool> opened(num_cameras(), false);
  for (int i = 0; i < num_cameras(); ++i) opened[i] = TryOpen(i);
  for (int i = 0; i < num_cameras(); ++i) {
    if (!opened[i] || !TryStream(i)) {
      std::lock_guard lock(mutex_);
      errors.push_back(slots_[i]->last_error);
    }
  }
  if (options_.reconnect) watchdog_ = std::thread([this] { Watchdog(); });
  return errors;
}

void CameraGroup::Watchdog() {
  const auto interval = std::chrono::nanoseconds(SecondsToNs(options_.reconnect_interval_s));
  std::unique_lock lock(mutex_);
  // Rounds start at most once per interval, counted from the previous
  // round's start: a GigE attempt on an absent camera already spends about a
  // second in discovery, and waiting a whole interval after it would double
  // the time to notice the camera's return. A loss wakes the watchdog at once.
  auto next_round = std::chrono::steady_clock::now() + interval;
  while (!stopping_) {
    wake_.wait_until(lock, next_round);
    if (stopping_) break;
    next_round = std::chrono::steady_clock::now() + interval;
    for (int i = 0; i < num_cameras() && !stopping_; ++i) {
      Slot& slot = *slots_[i];
      if (slot.lost.load() && slot.status == GroupCameraStatus::kStreaming) {
        slot.status = GroupCameraStatus::kLost;
        slot.last_error = "lost";
      }
      if (slot.status != GroupCameraStatus::kFailed && slot.status != GroupCameraStatus::kLost)
        continue;
      lock.unlock();
      TryStart(i);
      lock.lock();
    }
  }
}

void CameraGroup::Stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (watchdog_.joinable()) watchdog_.join();
  for (int i = 0; i < num_cameras(); ++i) {
    try {
      cameras_[i].device->Close();
    } catch (const std::exception& e) {
      GetLogger("acquisition")->warn("{}", e.what());
    }
    sync_->SetCameraActive(i, false);  // not waited for any more
    std::lock_guard lock(mutex_);
    slots_[i]->status = GroupCameraStatus::kStopped;
  }
}

std::vector<GroupCameraState> CameraGroup::status() const {
  std::vector<GroupCameraState> out;
  std::lock_guard lock(mutex_);
  for (int i = 0; i < static_cast<int>(cameras_.size()); ++i) {
    GroupCameraState s;
    s.name = cameras_[i].device->name();
    s.status = slots_[i]->status;
    if (s.status == GroupCameraStatus::kStreaming && slots_[i]->lost.load())
      s.status = GroupCameraStatus::kLost;
    s.last_error = slots_[i]->last_error;
    s.reconnects = slots_[i]->reconnects;
    s.stats = cameras_[i].device->stats();
    out.push_back(s);
  }
  return out;
}

}  // namespace stagecap
