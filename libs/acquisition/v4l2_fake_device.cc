#include "acquisition/v4l2_fake_device.h"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sys/mman.h>
#include <unistd.h>

#include "acquisition/pixel_convert.h"
#include "core/time.h"

namespace stagecap {

FakeV4l2Device::FakeV4l2Device() : FakeV4l2Device(Settings{}) {}

FakeV4l2Device::FakeV4l2Device(Settings settings) : s_(std::move(settings)) {
  if (s_.formats.empty()) s_.formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
  fourcc_ = s_.formats[0];
  width_ = s_.sizes[0].first;
  height_ = s_.sizes[0].second;
}

FakeV4l2Device::~FakeV4l2Device() {
  if (fd_ >= 0) ::close(fd_);
}

int FakeV4l2Device::Open(const std::string& path) {
  std::lock_guard lock(mutex_);
  if (path != s_.path || unplugged_) {
    errno = ENOENT;
    return -1;
  }
  if (fd_ < 0) fd_ = ::open("/dev/null", O_RDWR);
  ++opens_;
  return fd_;
}

int FakeV4l2Device::Close(int fd) {
  std::lock_guard lock(mutex_);
  if (fd != fd_ || opens_ == 0) {
    errno = EBADF;
    return -1;
  }
  if (--opens_ == 0) {  // the kernel frees buffers and stops on last close
    streaming_ = false;
    buffers_.clear();
  }
  return 0;
}

cv::Mat FakeV4l2Device::Pattern(std::uint32_t sequence) const {
  cv::Mat bgr(height_, width_, CV_8UC3);
  // Four colour bars that move by 8 pixels per frame.
  const cv::Vec3b bars[4] = {{200, 40, 40}, {40, 200, 40}, {40, 40, 200}, {200, 200, 200}};
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x)
      bgr.at<cv::Vec3b>(y, x) = bars[((x + 8 * sequence) * 4 / bgr.cols) % 4];
  return bgr;
}

void FakeV4l2Device::FillLocked(Buffer& b, std::uint32_t sequence) {
  const cv::Mat bgr = Pattern(sequence);
  if (fourcc_ == V4L2_PIX_FMT_MJPEG) {
    std::vector<std::uint8_t> jpg;
    cv::imencode(".jpg", bgr, jpg, {cv::IMWRITE_JPEG_QUALITY, 95});
    const std::size_t n = std::min(jpg.size(), b.data.size());
    std::memcpy(b.data.data(), jpg.data(), n);
    b.bytesused = static_cast<std::uint32_t>(n);
  } else {
    const PixelFormat f = fourcc_ == V4L2_PIX_FMT_YUYV   ? PixelFormat::kYuyv
                          : fourcc_ == V4L2_PIX_FMT_GREY ? PixelFormat::kMono8
                                                         : PixelFormat::kBgr8;
    const auto raw = ConvertFromBgr(bgr, f);
    std::memcpy(b.data.data(), raw.data(), std::min(raw.size(), b.data.size()));
    b.bytesused = static_cast<std::uint32_t>(raw.size());
  }
}

bool FakeV4l2Device::FrameDueLocked(std::int64_t now) const {
  if (!streaming_ || now < next_frame_ns_) return false;
  for (const Buffer& b : buffers_)
    if (b.queued) return true;
  return false;
}

int FakeV4l2Device::Ioctl(int fd, unsigned long request, void* arg) {
  std::lock_guard lock(mutex_);
  if (unplugged_) {
    errno = ENODEV;
    return -1;
  }
  if (fd != fd_ || opens_ == 0) {
    errno = EBADF;
    return -1;
  }
  return IoctlLocked(request, arg);
}

int FakeV4l2Device::IoctlLocked(unsigned long request, void* arg) {
  auto fail = [](int e) {
    errno = e;
    return -1;
  };
  const std::uint32_t bpp = fourcc_ == V4L2_PIX_FMT_YUYV ? 2 : fourcc_ == V4L2_PIX_FMT_GREY ? 1 : 3;
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* c = static_cast<v4l2_capability*>(arg);
      std::memset(c, 0, sizeof(*c));
      std::snprintf(reinterpret_cast<char*>(c->driver), sizeof(c->driver), "fakev4l2");
      std::snprintf(reinterpret_cast<char*>(c->card), sizeof(c->card), "Fake V4L2 camera");
      std::snprintf(reinterpret_cast<char*>(c->bus_info), sizeof(c->bus_info), "fake:0");
      c->version = (6u << 16) | (1u << 8);  // 6.1.0
      c->device_caps = V4L2_CAP_VIDEO_CAPTURE | (s_.streaming_cap ? V4L2_CAP_STREAMING : 0);
      c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* d = static_cast<v4l2_fmtdesc*>(arg);
      if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= s_.formats.size())
        return fail(EINVAL);
      const std::uint32_t index = d->index;
      std::memset(d, 0, sizeof(*d));
      d->index = index;
      d->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      d->pixelformat = s_.formats[index];
      if (d->pixelformat == V4L2_PIX_FMT_MJPEG) d->flags = V4L2_FMT_FLAG_COMPRESSED;
      std::snprintf(reinterpret_cast<char*>(d->description), sizeof(d->description), "fmt%u",
                    index);
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto* f = static_cast<v4l2_frmsizeenum*>(arg);
      if (std::find(s_.formats.begin(), s_.formats.end(), f->pixel_format) == s_.formats.end() ||
          f->index >= s_.sizes.size())
        return fail(EINVAL);
      f->type = V4L2_FRMSIZE_TYPE_DISCRETE;
      f->discrete.width = s_.sizes[f->index].first;
      f->discrete.height = s_.sizes[f->index].second;
      return 0;
    }
    case VIDIOC_ENUM_FRAMEINTERVALS: {
      auto* f = static_cast<v4l2_frmivalenum*>(arg);
      if (f->index > 0) return fail(EINVAL);
      f->type = V4L2_FRMIVAL_TYPE_CONTINUOUS;
      f->stepwise.min = {1, 120};
      f->stepwise.max = {1, 1};
      f->stepwise.step = {1, 1};
      return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT: {
      auto* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      std::uint32_t w = width_, h = height_, cc = fourcc_;
      if (request != VIDIOC_G_FMT) {
        if (request == VIDIOC_S_FMT && (!buffers_.empty() || streaming_)) return fail(EBUSY);
        cc = std::find(s_.formats.begin(), s_.formats.end(), f->fmt.pix.pixelformat) !=
                     s_.formats.end()
                 ? f->fmt.pix.pixelformat
                 : s_.formats[0];
        // Nearest supported size, as drivers do.
        long best = -1;
        for (const auto& [sw, sh] : s_.sizes) {
          const long d = std::labs(static_cast<long>(sw) - f->fmt.pix.width) +
                         std::labs(static_cast<long>(sh) - f->fmt.pix.height);
          if (best < 0 || d < best) best = d, w = sw, h = sh;
        }
        if (request == VIDIOC_S_FMT) width_ = w, height_ = h, fourcc_ = cc;
      }
      const std::uint32_t b = cc == V4L2_PIX_FMT_YUYV ? 2 : cc == V4L2_PIX_FMT_GREY ? 1 : 3;
      std::memset(&f->fmt.pix, 0, sizeof(f->fmt.pix));
      f->fmt.pix.width = w;
      f->fmt.pix.height = h;
      f->fmt.pix.pixelformat = cc;
      f->fmt.pix.field = V4L2_FIELD_NONE;
      f->fmt.pix.bytesperline = cc == V4L2_PIX_FMT_MJPEG ? 0 : w * b;
      f->fmt.pix.sizeimage = w * h * (cc == V4L2_PIX_FMT_MJPEG ? 2 : b);
      f->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
      return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
      auto* p = static_cast<v4l2_streamparm*>(arg);
      if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
      if (request == VIDIOC_S_PARM) {
        if (!s_.has_timeperframe) return fail(ENOTTY);
        const auto& t = p->parm.capture.timeperframe;
        if (t.numerator == 0 || t.denominator == 0) return fail(EINVAL);
        fps_num_ = t.numerator;
        fps_den_ = t.denominator;
      }
      std::memset(&p->parm, 0, sizeof(p->parm));
      p->parm.capture.capability = s_.has_timeperframe ? V4L2_CAP_TIMEPERFRAME : 0;
      p->parm.capture.timeperframe = {fps_num_, fps_den_};
      return 0;
    }
    case VIDIOC_QUERYCTRL: {
      auto* q = static_cast<v4l2_queryctrl*>(arg);
      const std::uint32_t id = q->id;
      std::memset(q, 0, sizeof(*q));
      q->id = id;
      q->type = V4L2_CTRL_TYPE_INTEGER;
      q->step = 1;
      if (id == V4L2_CID_EXPOSURE_ABSOLUTE) {
        q->minimum = 1, q->maximum = 5000, q->default_value = 100;
      } else if (id == V4L2_CID_GAIN) {
        q->minimum = 0, q->maximum = 100, q->default_value = 10;
      } else if (id == V4L2_CID_EXPOSURE_AUTO) {
        q->type = V4L2_CTRL_TYPE_MENU, q->minimum = 0, q->maximum = 3, q->default_value = 3;
      } else {
        return fail(EINVAL);
      }
      std::snprintf(reinterpret_cast<char*>(q->name), sizeof(q->name), "ctrl %u", id);
      return 0;
    }
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL: {
      auto* c = static_cast<v4l2_control*>(arg);
      std::int32_t* v = c->id == V4L2_CID_EXPOSURE_ABSOLUTE ? &exposure_
                        : c->id == V4L2_CID_GAIN            ? &gain_
                        : c->id == V4L2_CID_EXPOSURE_AUTO   ? &exposure_auto_
                                                            : nullptr;
      if (v == nullptr) return fail(EINVAL);
      if (request == VIDIOC_G_CTRL) {
        c->value = *v;
      } else {
        if (c->id == V4L2_CID_EXPOSURE_ABSOLUTE && exposure_auto_ != V4L2_EXPOSURE_MANUAL)
          return fail(EACCES);  // inactive while auto exposure is on
        *v = c->value;
      }
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* r = static_cast<v4l2_requestbuffers*>(arg);
      if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP)
        return fail(EINVAL);
      if (streaming_) return fail(EBUSY);
      for (const Buffer& b : buffers_)
        if (b.mapped) return fail(EBUSY);
      buffers_.clear();
      r->count = std::min(r->count, s_.max_buffers);
      const std::size_t size =
          static_cast<std::size_t>(width_) * height_ * (fourcc_ == V4L2_PIX_FMT_MJPEG ? 2 : bpp);
      buffers_.resize(r->count);
      for (Buffer& b : buffers_) b.data.assign(size, 0);
      return 0;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP ||
          b->index >= buffers_.size())
        return fail(EINVAL);
      Buffer& buf = buffers_[b->index];
      if (request == VIDIOC_QBUF) {
        if (buf.queued) return fail(EINVAL);
        buf.queued = true;
      }
      b->length = static_cast<std::uint32_t>(buf.data.size());
      b->m.offset = b->index * 0x100000u;
      b->flags = buf.queued ? V4L2_BUF_FLAG_QUEUED : 0;
      return 0;
    }
    case VIDIOC_DQBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (!streaming_) return fail(EINVAL);
      const std::int64_t now = MonotonicNowNs();
      if (!FrameDueLocked(now)) return fail(EAGAIN);
      for (std::uint32_t i = 0; i < buffers_.size(); ++i) {
        Buffer& buf = buffers_[i];
        if (!buf.queued) continue;
        const std::uint32_t seq = sequence_++;
        FillLocked(buf, seq);
        buf.queued = false;
        b->index = i;
        b->bytesused = buf.bytesused;
        b->sequence = seq;
        b->field = V4L2_FIELD_NONE;
        b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC |
                   (s_.corrupt_every_10th && seq % 10 == 9 ? V4L2_BUF_FLAG_ERROR : 0);
        b->timestamp.tv_sec = next_frame_ns_ / kNsPerSecond;
        b->timestamp.tv_usec = (next_frame_ns_ % kNsPerSecond) / 1000;
        const std::int64_t period = static_cast<std::int64_t>(1e9 * fps_num_ / fps_den_);
        next_frame_ns_ += period;
        if (next_frame_ns_ < now - period) next_frame_ns_ = now;  // fell behind: skip ahead
        return 0;
      }
      return fail(EAGAIN);
    }
    case VIDIOC_STREAMON: {
      if (buffers_.empty()) return fail(EINVAL);
      streaming_ = true;
      next_frame_ns_ = MonotonicNowNs() + static_cast<std::int64_t>(1e9 * fps_num_ / fps_den_);
      return 0;
    }
    case VIDIOC_STREAMOFF: {
      streaming_ = false;
      for (Buffer& b : buffers_) b.queued = false;
      return 0;
    }
    default:
      return fail(ENOTTY);
  }
}

void* FakeV4l2Device::Mmap(std::size_t length, int fd, std::int64_t offset) {
  std::lock_guard lock(mutex_);
  const std::size_t index = static_cast<std::size_t>(offset / 0x100000);
  if (unplugged_ || fd != fd_ || index >= buffers_.size() || length > buffers_[index].data.size()) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  buffers_[index].mapped = true;
  return buffers_[index].data.data();
}

int FakeV4l2Device::Munmap(void* addr, std::size_t) {
  std::lock_guard lock(mutex_);
  for (Buffer& b : buffers_)
    if (b.data.data() == addr) {
      b.mapped = false;
      return 0;
    }
  if (unplugged_) return 0;  // the buffers went with the device
  errno = EINVAL;
  return -1;
}

int FakeV4l2Device::Poll(int, int timeout_ms, bool* hangup) {
  const std::int64_t end = MonotonicNowNs() + timeout_ms * 1'000'000LL;
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (unplugged_) {
        *hangup = true;
        return 1;
      }
      *hangup = false;
      if (FrameDueLocked(MonotonicNowNs())) return 1;
    }
    if (MonotonicNowNs() >= end) return 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void FakeV4l2Device::Unplug() {
  std::lock_guard lock(mutex_);
  unplugged_ = true;
  streaming_ = false;
}

void FakeV4l2Device::Replug() {
  std::lock_guard lock(mutex_);
  unplugged_ = false;
  streaming_ = false;
  buffers_.clear();
  sequence_ = 0;
}

bool FakeV4l2Device::streaming() const {
  std::lock_guard lock(mutex_);
  return streaming_;
}
int FakeV4l2Device::open_count() const {
  std::lock_guard lock(mutex_);
  return opens_;
}
int FakeV4l2Device::mapped_count() const {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (const Buffer& b : buffers_) n += b.mapped;
  return n;
}
std::int32_t FakeV4l2Device::control(std::uint32_t id) const {
  std::lock_guard lock(mutex_);
  return id == V4L2_CID_EXPOSURE_ABSOLUTE ? exposure_
         : id == V4L2_CID_GAIN            ? gain_
                                          : exposure_auto_;
}
double FakeV4l2Device::fps() const {
  std::lock_guard lock(mutex_);
  return static_cast<double>(fps_den_) / fps_num_;
}

}  // namespace stagecap
