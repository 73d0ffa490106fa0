#include "acquisition/v4l2_camera.h"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <fmt/format.h>
#include <libv4l-plugin.h>
#include <libv4lconvert.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "core/logging.h"

namespace stagecap {

namespace {

class SystemOps : public V4l2DeviceOps {
 public:
  int Open(const std::string& path) override { return ::open(path.c_str(), O_RDWR | O_NONBLOCK); }
  int Close(int fd) override { return ::close(fd); }
  int Ioctl(int fd, unsigned long request, void* arg) override {
    int r;
    do {
      r = ::ioctl(fd, request, arg);
    } while (r == -1 && errno == EINTR);
    return r;
  }
  void* Mmap(std::size_t length, int fd, std::int64_t offset) override {
    return ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
  }
  int Munmap(void* addr, std::size_t length) override { return ::munmap(addr, length); }
  int Poll(int fd, int timeout_ms, bool* hangup) override {
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    *hangup = r > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL));
    return r;
  }
};

// libv4lconvert calls back into our ops (priv is the V4l2DeviceOps*).
int ConvertIoctl(void* priv, int fd, unsigned long request, void* arg) {
  return static_cast<V4l2DeviceOps*>(priv)->Ioctl(fd, request, arg);
}
ssize_t ConvertRead(void*, int, void*, size_t) {
  errno = EINVAL;  // streaming only
  return -1;
}
const libv4l_dev_ops kConvertOps = {nullptr, nullptr, ConvertIoctl, ConvertRead, nullptr, nullptr,
                                    nullptr, nullptr, nullptr,      nullptr,     nullptr, nullptr};

std::string FourCcName(std::uint32_t f) {
  std::string s;
  for (int i = 0; i < 4; ++i) s += static_cast<char>((f >> (8 * i)) & 0xff);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

std::string Errno() { return std::strerror(errno); }

}  // namespace

std::shared_ptr<V4l2DeviceOps> SystemV4l2Ops() {
  static auto ops = std::make_shared<SystemOps>();
  return ops;
}

std::uint32_t V4l2FourCc(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return V4L2_PIX_FMT_GREY;
    case PixelFormat::kBayerRg8:
      return V4L2_PIX_FMT_SRGGB8;
    case PixelFormat::kBayerGr8:
      return V4L2_PIX_FMT_SGRBG8;
    case PixelFormat::kBayerGb8:
      return V4L2_PIX_FMT_SGBRG8;
    case PixelFormat::kBayerBg8:
      return V4L2_PIX_FMT_SBGGR8;
    case PixelFormat::kRgb8:
      return V4L2_PIX_FMT_RGB24;
    case PixelFormat::kBgr8:
      return V4L2_PIX_FMT_BGR24;
    case PixelFormat::kYuyv:
      return V4L2_PIX_FMT_YUYV;
    case PixelFormat::kMjpeg:
      return V4L2_PIX_FMT_MJPEG;
  }
  return 0;
}

std::vector<CameraInfo> ListV4l2Cameras(const std::shared_ptr<V4l2DeviceOps>& ops) {
  std::vector<CameraInfo> out;
  std::error_code ec;
  std::vector<std::string> paths;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("video", 0) == 0) paths.push_back(e.path().string());
  }
  std::sort(paths.begin(), paths.end());
  for (const std::string& path : paths) {
    const int fd = ops->Open(path);
    if (fd < 0) continue;
    v4l2_capability cap{};
    if (ops->Ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
      const std::uint32_t caps =
          (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
      if ((caps & V4L2_CAP_VIDEO_CAPTURE) && (caps & V4L2_CAP_STREAMING)) {
        CameraInfo c;
        c.backend = "v4l2";
        c.id = path;
        c.model = reinterpret_cast<const char*>(cap.card);
        c.serial = reinterpret_cast<const char*>(cap.bus_info);
        c.protocol = reinterpret_cast<const char*>(cap.driver);
        out.push_back(c);
      }
    }
    ops->Close(fd);
  }
  return out;
}

V4l2Camera::V4l2Camera(std::string name, std::string device_path,
                       std::shared_ptr<V4l2DeviceOps> ops)
    : CameraDevice(std::move(name)), path_(std::move(device_path)), ops_(std::move(ops)) {}

V4l2Camera::~V4l2Camera() {
  try {
    Close();
  } catch (const std::exception& e) {
    GetLogger("acquisition")->warn("{}", e.what());
  }
}

int V4l2Camera::Xioctl(unsigned long request, void* arg) {
  const int r = ops_->Ioctl(fd_, request, arg);
  if (r == -1 && errno == ENODEV) gone_ = true;
  return r;
}

void V4l2Camera::DoOpen() {
  gone_ = false;
  fd_ = ops_->Open(path_);
  if (fd_ < 0) Fail(fmt::format("cannot open V4L2 device {}: {}", path_, Errno()));
  v4l2_capability cap{};
  if (Xioctl(VIDIOC_QUERYCAP, &cap) != 0) {
    const std::string e = Errno();
    ops_->Close(fd_);
    fd_ = -1;
    Fail(fmt::format("{} is not a V4L2 device (VIDIOC_QUERYCAP: {})", path_, e));
  }
  const std::uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    ops_->Close(fd_);
    fd_ = -1;
    Fail(fmt::format("{} cannot stream video capture (capabilities 0x{:08x})", path_, caps));
  }
  convert_ = v4lconvert_create_with_dev_ops(fd_, ops_.get(), &kConvertOps);
  if (convert_ == nullptr) {
    ops_->Close(fd_);
    fd_ = -1;
    Fail(fmt::format("{}: libv4lconvert could not attach", path_));
  }
  info_.backend = "v4l2";
  info_.id = path_;
  info_.model = reinterpret_cast<const char*>(cap.card);
  info_.serial = reinterpret_cast<const char*>(cap.bus_info);
  info_.protocol = reinterpret_cast<const char*>(cap.driver);
}

std::vector<std::string> V4l2Camera::DeviceFormats() const {
  std::vector<std::string> out;
  for (std::uint32_t i = 0;; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (ops_->Ioctl(fd_, VIDIOC_ENUM_FMT, &d) != 0) break;
    out.push_back(FourCcName(d.pixelformat));
  }
  return out;
}

void V4l2Camera::DoConfigure(const StreamConfig& config) {
  const std::uint32_t want = V4l2FourCc(config.pixel_format);
  const std::vector<std::string> offered = DeviceFormats();
  if (std::find(offered.begin(), offered.end(), FourCcName(want)) == offered.end())
    Fail(fmt::format(
        "pixel format {} not supported by {} (device offers: {})",
        PixelFormatName(config.pixel_format), path_,
        offered.empty() ? std::string("none") : fmt::format("{}", fmt::join(offered, ", "))));
  if (config.offset_x != 0 || config.offset_y != 0)
    Fail("V4L2 capture has no region offset here (set offset [0, 0])");
  if (config.trigger != TriggerMode::kFreeRun) Fail("V4L2 cameras are free-running only");
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = config.width;
  fmt.fmt.pix.height = config.height;
  fmt.fmt.pix.pixelformat = want;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (Xioctl(VIDIOC_S_FMT, &fmt) != 0) Fail(fmt::format("{}: VIDIOC_S_FMT: {}", path_, Errno()));
  if (fmt.fmt.pix.pixelformat != want || static_cast<int>(fmt.fmt.pix.width) != config.width ||
      static_cast<int>(fmt.fmt.pix.height) != config.height)
    Fail(fmt::format("{}x{} {} not accepted by {} (it chose {}x{} {})", config.width, config.height,
                     FourCcName(want), path_, fmt.fmt.pix.width, fmt.fmt.pix.height,
                     FourCcName(fmt.fmt.pix.pixelformat)));
  fourcc_ = want;
  bytes_per_line_ = fmt.fmt.pix.bytesperline;
  size_image_ = fmt.fmt.pix.sizeimage;
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(VIDIOC_G_PARM, &parm) == 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator =
        static_cast<std::uint32_t>(config.fps * 1000 + 0.5);
    if (Xioctl(VIDIOC_S_PARM, &parm) != 0)
      Fail(fmt::format("{}: VIDIOC_S_PARM: {}", path_, Errno()));
    const double got = static_cast<double>(parm.parm.capture.timeperframe.denominator) /
                       std::max<std::uint32_t>(1, parm.parm.capture.timeperframe.numerator);
    if (std::abs(got - config.fps) > 0.01 * config.fps)
      GetLogger("acquisition")
          ->warn("camera '{}': {} runs at {:.2f} fps (asked {:.2f})", name(), path_, got,
                 config.fps);
  }
  DoSetControls(config.controls);
}

void V4l2Camera::DoSetControls(const CameraControls& controls) {
  auto set = [&](std::uint32_t id, const char* what, double value) {
    v4l2_queryctrl q{};
    q.id = id;
    if (Xioctl(VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED))
      Fail(fmt::format("{} not supported by {}", what, path_));
    const auto v = static_cast<std::int32_t>(std::lround(value));
    if (v < q.minimum || v > q.maximum)
      Fail(fmt::format("{} {} out of range [{}, {}] on {}", what, v, q.minimum, q.maximum, path_));
    v4l2_control c{id, v};
    if (Xioctl(VIDIOC_S_CTRL, &c) != 0) Fail(fmt::format("{}: set {}: {}", path_, what, Errno()));
  };
  if (controls.exposure_us) {
    v4l2_control manual{V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL};
    Xioctl(VIDIOC_S_CTRL, &manual);  // absent on fixed-exposure devices
    set(V4L2_CID_EXPOSURE_ABSOLUTE, "exposure (100 us units)", *controls.exposure_us / 100.0);
  }
  if (controls.gain_db) set(V4L2_CID_GAIN, "gain", *controls.gain_db);
  if (controls.fps && state() == CameraState::kStreaming)
    Fail("the V4L2 frame rate can only change while not streaming");
}

void V4l2Camera::ReleaseBuffers() {
  for (const Mapping& m : mapped_) ops_->Munmap(m.addr, m.length);
  mapped_.clear();
  if (!gone_) {
    v4l2_requestbuffers req{};
    req.count = 0;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    Xioctl(VIDIOC_REQBUFS, &req);
  }
}

void V4l2Camera::DoStart() {
  v4l2_requestbuffers req{};
  req.count = config_.num_buffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(VIDIOC_REQBUFS, &req) != 0)
    Fail(fmt::format("{}: VIDIOC_REQBUFS: {}", path_, Errno()));
  if (req.count < 2) {
    ReleaseBuffers();
    Fail(fmt::format("{}: the driver granted {} buffers (need >= 2)", path_, req.count));
  }
  granted_ = static_cast<int>(req.count);
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Xioctl(VIDIOC_QUERYBUF, &b) != 0) {
      const std::string e = Errno();
      ReleaseBuffers();
      Fail(fmt::format("{}: VIDIOC_QUERYBUF {}: {}", path_, i, e));
    }
    void* addr = ops_->Mmap(b.length, fd_, b.m.offset);
    if (addr == MAP_FAILED) {
      const std::string e = Errno();
      ReleaseBuffers();
      Fail(fmt::format("{}: mmap buffer {}: {}", path_, i, e));
    }
    mapped_.push_back({addr, b.length});
  }
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Xioctl(VIDIOC_QBUF, &b) != 0) {
      const std::string e = Errno();
      ReleaseBuffers();
      Fail(fmt::format("{}: VIDIOC_QBUF {}: {}", path_, i, e));
    }
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(VIDIOC_STREAMON, &type) != 0) {
    const std::string e = Errno();
    ReleaseBuffers();
    Fail(fmt::format("{}: VIDIOC_STREAMON: {}", path_, e));
  }
  streaming_ = true;
  stop_ = false;
  thread_ = std::thread([this] { Run(); });
}

void V4l2Camera::Run() {
  v4l2_format src{};
  src.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  src.fmt.pix.width = config_.width;
  src.fmt.pix.height = config_.height;
  src.fmt.pix.pixelformat = fourcc_;
  src.fmt.pix.bytesperline = bytes_per_line_;
  src.fmt.pix.sizeimage = size_image_;
  src.fmt.pix.field = V4L2_FIELD_NONE;
  v4l2_format dst = src;
  dst.fmt.pix.pixelformat = V4L2_PIX_FMT_BGR24;
  dst.fmt.pix.bytesperline = config_.width * 3;
  dst.fmt.pix.sizeimage = config_.width * config_.height * 3;
  const TimestampNs loss_ns = SecondsToNs(config_.loss_timeout_s);
  TimestampNs last_ns = MonotonicNowNs();
  while (!stop_.load()) {
    bool hangup = false;
    const int r = ops_->Poll(fd_, 50, &hangup);
    const TimestampNs now = MonotonicNowNs();
    if (r < 0 || hangup) {
      if (r < 0 && errno == EINTR) continue;
      gone_ = true;
      ReportLoss(fmt::format("{} unplugged or failed ({})", path_, r < 0 ? Errno() : "POLLERR"));
      return;
    }
    if (r == 0) {
      if (now - last_ns > loss_ns)
        ReportLoss(fmt::format("no frame from {} for {:.1f} s", path_, NsToSeconds(now - last_ns)));
      continue;
    }
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (Xioctl(VIDIOC_DQBUF, &b) != 0) {
      if (errno == EAGAIN) continue;
      gone_ = gone_ || errno == ENODEV;
      ReportLoss(fmt::format("{}: VIDIOC_DQBUF: {}", path_, Errno()));
      return;
    }
    last_ns = now;
    FramePtr frame = pool().TryAcquire();
    if (!frame) {
      CountDrop();
    } else {
      frame->meta.frame_id = b.sequence;
      frame->meta.device_timestamp_ns =
          static_cast<TimestampNs>(b.timestamp.tv_sec) * kNsPerSecond +
          b.timestamp.tv_usec * 1000LL;
      frame->meta.host_timestamp_ns = now;
      frame->meta.status =
          (b.flags & V4L2_BUF_FLAG_ERROR) ? CaptureStatus::kIncomplete : CaptureStatus::kOk;
      const int n = v4lconvert_convert(
          convert_, &src, &dst, static_cast<unsigned char*>(mapped_[b.index].addr), b.bytesused,
          frame->image.data, static_cast<int>(frame->image.total() * 3));
      if (n < 0) {
        frame->meta.status = CaptureStatus::kIncomplete;
        GetLogger("acquisition")
            ->debug("camera '{}': conversion failed: {}", name(),
                    v4lconvert_get_error_message(convert_));
      }
    }
    if (Xioctl(VIDIOC_QBUF, &b) != 0 && errno == ENODEV) {
      if (frame) Deliver(std::move(frame));
      ReportLoss(fmt::format("{} unplugged", path_));
      return;
    }
    if (frame) Deliver(std::move(frame));
  }
}

void V4l2Camera::DoStop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (streaming_ && !gone_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);
  }
  streaming_ = false;
  ReleaseBuffers();
}

void V4l2Camera::DoClose() {
  if (convert_) v4lconvert_destroy(convert_);
  convert_ = nullptr;
  if (fd_ >= 0) ops_->Close(fd_);
  fd_ = -1;
}

}  // namespace stagecap
