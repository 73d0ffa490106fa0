#include "pipeline/remote_camera.h"

#include <chrono>

#include <fmt/format.h>

namespace stagecap {

RemoteCamera::RemoteCamera(std::string name, FusionLink& link, int camera)
    : CameraDevice(std::move(name)), link_(link), camera_(camera) {}

RemoteCamera::~RemoteCamera() {
  running_ = false;
  if (watchdog_.joinable()) watchdog_.join();
  link_.SetFrameHandler(camera_, {});
}

void RemoteCamera::DoOpen() {
  // Open only once its node streams it (a frame since it was lost, or
  // ever): a node that has just (re)joined may still be opening its cameras,
  // and a started camera is waited for.
  if (!link_.Connected(camera_))
    Fail(fmt::format("capture node '{}' is not connected", link_.OwnerOf(camera_)));
  if (link_.LastFrameNs(camera_) <= lost_at_ns_.load())
    Fail(fmt::format("capture node '{}' sends no frames of it", link_.OwnerOf(camera_)));
  info_.backend = "remote";
  info_.id = name();
  info_.protocol = "stagecap node link";
  info_.model = "on capture node " + link_.OwnerOf(camera_);
}

void RemoteCamera::DoConfigure(const StreamConfig&) {}

void RemoteCamera::DoStart() {
  last_frame_ns_ = MonotonicNowNs();
  running_ = true;
  link_.SetFrameHandler(camera_, [this](const RemoteViewFrame& f) { OnFrame(f); });
  // Loss: nothing for loss_timeout_s, or the node lost (checked every 50 ms).
  watchdog_ = std::thread([this] {
    while (running_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (!running_.load()) break;
      const double quiet_s = NsToSeconds(MonotonicNowNs() - last_frame_ns_.load());
      if (!link_.Connected(camera_)) {
        Lost();
        ReportLoss(fmt::format("capture node '{}' lost", link_.OwnerOf(camera_)));
        break;
      }
      if (quiet_s > config_.loss_timeout_s) {
        Lost();
        ReportLoss(fmt::format("no frame from capture node '{}' for {:.1f} s",
                               link_.OwnerOf(camera_), quiet_s));
        break;
      }
    }
  });
}

void RemoteCamera::Lost() {
  // No more frames until the group restarts it (a frame would reactivate it
  // in the synchronizer right after the loss deactivated it).
  lost_at_ns_ = link_.Now();
  running_ = false;
  link_.SetFrameHandler(camera_, {});
}

void RemoteCamera::DoStop() {
  link_.SetFrameHandler(camera_, {});
  running_ = false;
  if (watchdog_.joinable()) watchdog_.join();
}

void RemoteCamera::DoClose() {}

void RemoteCamera::DoSetControls(const CameraControls&) {
  Fail("controls of a remote camera are set on its capture node");
}

void RemoteCamera::OnFrame(const RemoteViewFrame& f) {
  if (!running_.load()) return;
  last_frame_ns_ = MonotonicNowNs();
  FramePtr frame = pool().TryAcquire();
  if (!frame) {
    CountDrop();
    return;
  }
  frame->image = cv::Mat();  // the pixels stay on the capture node
  frame->meta = f.meta;
  Deliver(std::move(frame));
}

}  // namespace stagecap
