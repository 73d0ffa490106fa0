#pragma once
// A fake V4L2 capture device behind V4l2DeviceOps, for tests (this VM has no
// /dev/video* and cannot load vivid). It implements the ioctls the backend and
// libv4lconvert use, with the kernel's state rules: S_FMT/REQBUFS are EBUSY
// while buffers are allocated or streaming, QBUF of a queued buffer is
// EINVAL, DQBUF is EAGAIN when no frame is ready (non-blocking fd) and EINVAL
// when not streaming, STREAMON needs buffers. Frames are produced at the set
// frame rate from a colour test pattern encoded as YUYV or MJPEG. Unplug()
// makes every later call fail with ENODEV and poll report POLLERR.
//
// Thread-safe (one mutex): the backend's acquisition thread and the test's
// thread may call in concurrently.

#include <cstdint>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "acquisition/v4l2_camera.h"

namespace stagecap {

class FakeV4l2Device : public V4l2DeviceOps {
 public:
  struct Settings {
    std::string path = "/dev/video-fake0";
    std::vector<std::uint32_t> formats;  // fourccs offered; default YUYV, MJPG
    std::vector<std::pair<int, int>> sizes{{640, 480}, {320, 240}};
    std::uint32_t max_buffers = 8;  // REQBUFS grants at most this many
    bool streaming_cap = true;
    bool has_timeperframe = true;
    bool corrupt_every_10th = false;  // V4L2_BUF_FLAG_ERROR on sequence % 10 == 9
  };
  FakeV4l2Device();
  explicit FakeV4l2Device(Settings settings);
  ~FakeV4l2Device() override;

  int Open(const std::string& path) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;
  void* Mmap(std::size_t length, int fd, std::int64_t offset) override;
  int Munmap(void* addr, std::size_t length) override;
  int Poll(int fd, int timeout_ms, bool* hangup) override;

  void Unplug();
  // Plugged back in: a fresh device (no buffers, sequence from 0).
  void Replug();
  // Inspection for tests.
  bool streaming() const;
  int open_count() const;
  int mapped_count() const;
  std::int32_t control(std::uint32_t id) const;
  double fps() const;
  // The BGR test pattern for frame `sequence` (what a converted frame should show).
  cv::Mat Pattern(std::uint32_t sequence) const;

 private:
  struct Buffer {
    std::vector<std::uint8_t> data;
    bool queued = false;
    bool mapped = false;
    std::uint32_t bytesused = 0;
  };
  int IoctlLocked(unsigned long request, void* arg);
  bool FrameDueLocked(std::int64_t now) const;
  void FillLocked(Buffer& b, std::uint32_t sequence);

  Settings s_;
  mutable std::mutex mutex_;
  int fd_ = -1;  // a real fd (from /dev/null) so libv4lconvert can fstat it
  int opens_ = 0;
  bool unplugged_ = false;
  std::uint32_t width_ = 640, height_ = 480, fourcc_ = 0;
  std::uint32_t fps_num_ = 1, fps_den_ = 30;
  std::vector<Buffer> buffers_;
  bool streaming_ = false;
  std::int64_t next_frame_ns_ = 0;
  std::uint32_t sequence_ = 0;
  std::int32_t exposure_ = 100, gain_ = 10, exposure_auto_ = 3;
};

}  // namespace stagecap
