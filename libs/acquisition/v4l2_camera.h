#pragma once
// V4L2 backend: USB (UVC) and other Video4Linux2 capture devices, mmap
// streaming, formats converted to BGR through libv4lconvert.
//
// Every system call goes through a V4l2DeviceOps object (open, close, ioctl,
// mmap, munmap, poll), injectable for tests: SystemV4l2Ops() is the real
// kernel; a fake device implements the same ioctls (tests build one without
// /dev/video*). libv4lconvert is created with the same ops
// (v4lconvert_create_with_dev_ops), so format enumeration and conversion see
// the same device.
//
// Negotiation on Configure: the configured pixel format (YUYV, MJPEG, Mono8 =
// GREY, RGB8/BGR8 = RGB24/BGR24, Bayer = SRGGB8...) must be one the device
// enumerates (VIDIOC_ENUM_FMT), else CameraError lists what it offers; the
// size must be accepted exactly by VIDIOC_S_FMT; the frame rate is set with
// VIDIOC_S_PARM (read back; a device without it keeps its rate). Controls:
// exposure_us -> V4L2_CID_EXPOSURE_ABSOLUTE (100 us units, manual exposure),
// gain_db -> V4L2_CID_GAIN (device units: V4L2 has no dB), range-checked with
// VIDIOC_QUERYCTRL.
//
// Streaming: VIDIOC_REQBUFS (the driver may grant fewer buffers than asked;
// at least 2), QUERYBUF + mmap, QBUF all, STREAMON; the acquisition thread
// polls, DQBUFs, converts into a pooled frame and QBUFs the buffer back.
// Metadata: frame_id = v4l2_buffer.sequence, device timestamp = the driver's
// timestamp (CLOCK_MONOTONIC for UVC), status incomplete when the driver
// flags V4L2_BUF_FLAG_ERROR. Hot-unplug (ENODEV / POLLERR) reports the camera
// lost; Close releases everything without touching the gone device twice.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "acquisition/camera_device.h"

struct v4lconvert_data;

namespace stagecap {

class V4l2DeviceOps {
 public:
  virtual ~V4l2DeviceOps() = default;
  // As the system calls: -1 and errno set on failure.
  virtual int Open(const std::string& path) = 0;
  virtual int Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* Mmap(std::size_t length, int fd, std::int64_t offset) = 0;  // MAP_FAILED on error
  virtual int Munmap(void* addr, std::size_t length) = 0;
  // > 0 when a buffer can be dequeued, 0 on timeout, -1 on error (errno);
  // *hangup is set when the device is gone (POLLERR/POLLHUP).
  virtual int Poll(int fd, int timeout_ms, bool* hangup) = 0;
};

std::shared_ptr<V4l2DeviceOps> SystemV4l2Ops();

// /dev/video* capture devices (empty on machines without any).
std::vector<CameraInfo> ListV4l2Cameras(
    const std::shared_ptr<V4l2DeviceOps>& ops = SystemV4l2Ops());

// V4L2 fourcc of a pixel format (0 when V4L2 has none).
std::uint32_t V4l2FourCc(PixelFormat f);

class V4l2Camera : public CameraDevice {
 public:
  V4l2Camera(std::string name, std::string device_path,
             std::shared_ptr<V4l2DeviceOps> ops = SystemV4l2Ops());
  ~V4l2Camera() override;

  // Buffers the driver granted at the last Start.
  int num_device_buffers() const { return granted_; }
  // Formats the device enumerates (fourcc strings like "YUYV"), after Open.
  std::vector<std::string> DeviceFormats() const;

 protected:
  void DoOpen() override;
  void DoConfigure(const StreamConfig& config) override;
  void DoStart() override;
  void DoStop() override;
  void DoClose() override;
  void DoSetControls(const CameraControls& controls) override;

 private:
  struct Mapping {
    void* addr = nullptr;
    std::size_t length = 0;
  };
  int Xioctl(unsigned long request, void* arg);
  void ReleaseBuffers();
  void Run();

  std::string path_;
  std::shared_ptr<V4l2DeviceOps> ops_;
  int fd_ = -1;
  v4lconvert_data* convert_ = nullptr;
  std::vector<Mapping> mapped_;
  std::uint32_t fourcc_ = 0;
  std::uint32_t bytes_per_line_ = 0, size_image_ = 0;
  bool streaming_ = false;
  int granted_ = 0;
  std::atomic<bool> gone_{false};
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

}  // namespace stagecap
