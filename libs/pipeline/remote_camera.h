#pragma once
// RemoteCamera: a camera of another host (a capture node), as the fusion
// node's CameraGroup sees it (docs/service.md "Scale-out"). Its frames are
// the ViewFrames that FusionLink receives for it: metadata only (the image
// stays on the capture node: FrameBuffer::image is empty), on the fusion
// clock; their detections wait in the link (FusionLink::Detections).
//
// States as any camera (camera_device.h): Open fails while the node hosting
// it is not connected (the group's watchdog retries), and a streaming camera
// that receives nothing for StreamConfig::loss_timeout_s, or whose node the
// link has lost, reports a loss, so its views are marked lost and the
// others go on; when the node rejoins, the watchdog starts it again.

#include <atomic>
#include <thread>

#include "acquisition/camera_device.h"
#include "pipeline/node_link.h"

namespace stagecap {

class RemoteCamera : public CameraDevice {
 public:
  // `link` must outlive the camera; camera: the studio's index of it.
  RemoteCamera(std::string name, FusionLink& link, int camera);
  ~RemoteCamera() override;

 protected:
  void DoOpen() override;
  void DoConfigure(const StreamConfig& config) override;
  void DoStart() override;
  void DoStop() override;
  void DoClose() override;
  void DoSetControls(const CameraControls& controls) override;

 private:
  void OnFrame(const RemoteViewFrame& frame);
  void Lost();  // on the watchdog thread, before ReportLoss

  FusionLink& link_;
  const int camera_;
  std::atomic<TimestampNs> last_frame_ns_{0};
  // When it was last lost (link clock): Open then needs a frame after it.
  std::atomic<TimestampNs> lost_at_ns_{-2};
  std::atomic<bool> running_{false};
  std::thread watchdog_;
};

}  // namespace stagecap
