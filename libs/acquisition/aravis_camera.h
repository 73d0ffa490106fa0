#pragma once
// Aravis backend: GigE Vision and USB3 Vision cameras (and Aravis' Fake
// cameras) through libaravis 0.8.
//
// Cameras are opened by Aravis device id ("Aravis-Fake-GV01", "Fake_1",
// "Basler-21234567") or by serial number; the id is always passed to Aravis
// (arv_camera_new(NULL) would pick any camera). Ids starting with "Fake"
// enable Aravis' in-process Fake interface (no network; every Open makes an
// independent fake camera).
//
// GigE Vision specifics applied on Configure: packet size 1400 bytes, packet
// socket disabled (the loopback path sees nothing on it), automatic socket
// buffer (the default one loses most packets at high rates). Every setting is
// written explicitly at Configure (cameras remember settings between
// sessions). Transport formats Mono8, Bayer*8, RGB8, BGR8 and YUYV are
// converted to BGR on the acquisition thread; a buffer that did not arrive
// complete (missing packets, timeout) is delivered black with its status.
//
// Loss: a free-running camera that delivers no buffer for
// StreamConfig::loss_timeout_s, or whose control channel is lost
// ("control-lost"), is reported lost; its owner reopens it. A lost camera's
// Aravis objects are released on a thread of their own (GigE Vision retries
// its goodbye to an absent camera for seconds), so the reopen does not wait.
//
// Threading: as CameraDevice; one acquisition thread per streaming camera.
// Device discovery and opening are serialized process-wide (Aravis' device
// list is global).

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "acquisition/camera_device.h"

namespace stagecap {

// The connected Aravis cameras (GigE discovery takes about a second).
// include_fake adds the in-process Fake interface's camera.
std::vector<CameraInfo> ListAravisCameras(bool include_fake);

class AravisCamera : public CameraDevice {
 public:
  AravisCamera(std::string name, std::string id_or_serial);
  ~AravisCamera() override;

  // Reads exposure, gain and frame rate back from the device (opened or later).
  CameraControls ReadControls() const;
  // Whether device timestamps are PTP (IEEE 1588) after Configure.
  bool ptp_enabled() const { return ptp_enabled_; }

 protected:
  void DoOpen() override;
  void DoConfigure(const StreamConfig& config) override;
  void DoStart() override;
  void DoStop() override;
  void DoClose() override;
  void DoSetControls(const CameraControls& controls) override;
  void DoSoftwareTrigger() override;

 private:
  struct Impl;
  void Run();

  std::string id_or_serial_;
  Impl* impl_;
  std::thread thread_;
  std::thread releasing_;  // drops a lost camera's Aravis objects; joined before the next one
  std::atomic<bool> stop_{false};
  bool ptp_enabled_ = false;
};

}  // namespace stagecap
