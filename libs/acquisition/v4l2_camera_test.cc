// V4L2 backend against the fake device (no /dev/video* on this VM): format
// negotiation through libv4lconvert, the buffer queue state machine, controls,
// error paths and hot-unplug.
#include "acquisition/v4l2_camera.h"

#include <mutex>
#include <thread>

#include <catch2/catch.hpp>
#include <linux/videodev2.h>
#include <opencv2/imgproc.hpp>

#include "acquisition/camera_group.h"
#include "acquisition/v4l2_fake_device.h"

namespace stagecap {
namespace {

struct Capture {
  std::mutex m;
  std::vector<FrameMetadata> meta;
  std::vector<double> pattern_error;  // mean abs difference to the fake's pattern
};

// Streams until min_frames have arrived (or 10 s), then stops. The callback
// only keeps the frames (slow work on the camera's thread would make the
// driver drop frames on a slow build); they are compared after Stop.
void Collect(V4l2Camera& cam, FakeV4l2Device& dev, Capture& cap, std::size_t min_frames) {
  std::vector<cv::Mat> images;
  cam.Start([&](FramePtr f) {
    std::lock_guard lock(cap.m);
    cap.meta.push_back(f->meta);
    images.push_back(f->image.clone());
  });
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < end) {
    {
      std::lock_guard lock(cap.m);
      if (cap.meta.size() >= min_frames) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  cam.Stop();
  for (std::size_t i = 0; i < images.size(); ++i) {
    cv::Mat diff;
    cv::absdiff(images[i], dev.Pattern(static_cast<std::uint32_t>(cap.meta[i].frame_id)), diff);
    const cv::Scalar m = cv::mean(diff);
    cap.pattern_error.push_back((m[0] + m[1] + m[2]) / 3);
  }
}

TEST_CASE("V4L2 YUYV: negotiated, controls set, frames converted to the device's pattern") {
  auto dev = std::make_shared<FakeV4l2Device>();
  V4l2Camera cam("usb_a", "/dev/video-fake0", dev);
  cam.Open();
  CHECK(cam.info().protocol == "fakev4l2");
  CHECK(cam.DeviceFormats() == std::vector<std::string>{"YUYV", "MJPG"});
  StreamConfig config;
  config.pixel_format = PixelFormat::kYuyv;
  config.fps = 50;
  config.num_buffers = 32;
  config.controls.exposure_us = 2000;
  config.controls.gain_db = 40;
  cam.Configure(config);
  CHECK(dev->control(V4L2_CID_EXPOSURE_ABSOLUTE) == 20);  // 100 us units
  CHECK(dev->control(V4L2_CID_EXPOSURE_AUTO) == V4L2_EXPOSURE_MANUAL);
  CHECK(dev->control(V4L2_CID_GAIN) == 40);
  CHECK(dev->fps() == Approx(50));
  Capture cap;
  Collect(cam, *dev, cap, 15);
  CHECK(cam.num_device_buffers() == 8);  // the driver granted fewer than asked
  REQUIRE(cap.meta.size() >= 15);
  for (std::size_t i = 1; i < cap.meta.size(); ++i) {
    CHECK(cap.meta[i].frame_id == cap.meta[i - 1].frame_id + 1);
    // 50 fps: the driver's timestamps are 20 ms apart, later when a slow
    // build (a sanitizer's) keeps the fake from producing in time, never
    // sooner.
    CHECK(cap.meta[i].device_timestamp_ns - cap.meta[i - 1].device_timestamp_ns >= 20'000'000);
    CHECK(cap.meta[i].status == CaptureStatus::kOk);
  }
  for (double e : cap.pattern_error) CHECK(e < 12);
  CHECK_FALSE(dev->streaming());
  CHECK(dev->mapped_count() == 0);  // Stop unmapped everything
  cam.Close();
  CHECK(dev->open_count() == 0);
}

TEST_CASE("V4L2 MJPEG at 320x240 is decoded by libv4lconvert") {
  auto dev = std::make_shared<FakeV4l2Device>();
  V4l2Camera cam("usb_mjpg", "/dev/video-fake0", dev);
  cam.Open();
  StreamConfig config;
  config.width = 320;
  config.height = 240;
  config.pixel_format = PixelFormat::kMjpeg;
  config.fps = 30;
  cam.Configure(config);
  Capture cap;
  Collect(cam, *dev, cap, 6);
  REQUIRE(cap.meta.size() >= 6);
  for (double e : cap.pattern_error) CHECK(e < 12);
}

TEST_CASE("V4L2 frames the driver flags as errors are delivered as incomplete") {
  FakeV4l2Device::Settings s;
  s.corrupt_every_10th = true;
  auto dev = std::make_shared<FakeV4l2Device>(s);
  V4l2Camera cam("usb_err", s.path, dev);
  cam.Open();
  StreamConfig config;
  config.pixel_format = PixelFormat::kYuyv;
  config.fps = 100;
  cam.Configure(config);
  Capture cap;
  Collect(cam, *dev, cap, 20);
  REQUIRE(cap.meta.size() >= 20);
  for (const auto& m : cap.meta)
    CHECK((m.status == CaptureStatus::kIncomplete) == (m.frame_id % 10 == 9));
  CHECK(cam.stats().incomplete > 0);
}

TEST_CASE("V4L2 negotiation errors name the camera and say what the device offers") {
  auto dev = std::make_shared<FakeV4l2Device>();
  V4l2Camera cam("usb_bad", "/dev/video-fake0", dev);
  cam.Open();
  StreamConfig config;
  config.pixel_format = PixelFormat::kMono8;
  CHECK_THROWS_WITH(cam.Configure(config), Catch::Contains("usb_bad") &&
                                               Catch::Contains("Mono8 not supported") &&
                                               Catch::Contains("YUYV, MJPG"));
  config.pixel_format = PixelFormat::kYuyv;
  config.width = 800;
  config.height = 600;
  CHECK_THROWS_WITH(cam.Configure(config),
                    Catch::Contains("800x600") && Catch::Contains("640x480"));
  config.width = 640;
  config.height = 480;
  config.controls.exposure_us = 1e7;
  CHECK_THROWS_WITH(cam.Configure(config), Catch::Contains("out of range"));
  CHECK(cam.state() == CameraState::kOpened);

  V4l2Camera missing("usb_missing", "/dev/video-nope", dev);
  CHECK_THROWS_WITH(missing.Open(),
                    Catch::Contains("usb_missing") && Catch::Contains("/dev/video-nope"));

  FakeV4l2Device::Settings s;
  s.streaming_cap = false;
  V4l2Camera no_stream("usb_ro", s.path, std::make_shared<FakeV4l2Device>(s));
  CHECK_THROWS_WITH(no_stream.Open(), Catch::Contains("cannot stream"));
}

TEST_CASE("V4L2 hot-unplug mid-stream: reported lost, closed cleanly, reopen fails clearly") {
  auto dev = std::make_shared<FakeV4l2Device>();
  V4l2Camera cam("usb_unplug", "/dev/video-fake0", dev);
  cam.Open();
  StreamConfig config;
  config.pixel_format = PixelFormat::kYuyv;
  config.fps = 60;
  cam.Configure(config);
  std::mutex m;
  int frames = 0;
  std::string reason;
  cam.Start(
      [&](FramePtr) {
        std::lock_guard lock(m);
        ++frames;
      },
      [&](const std::string& r) {
        std::lock_guard lock(m);
        reason = r;
      });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  dev->Unplug();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  CHECK(cam.lost());
  {
    std::lock_guard lock(m);
    CHECK(frames > 3);
    CHECK(reason.find("unplugged") != std::string::npos);
  }
  cam.Close();
  CHECK(dev->mapped_count() == 0);
  CHECK(dev->open_count() == 0);
  CHECK_THROWS_WITH(cam.Open(), Catch::Contains("usb_unplug"));
}

TEST_CASE("the fake device enforces the kernel's buffer state rules") {
  // The backend is only as well tested as the fake is strict.
  FakeV4l2Device dev;
  const int fd = dev.Open("/dev/video-fake0");
  REQUIRE(fd >= 0);
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  CHECK(dev.Ioctl(fd, VIDIOC_STREAMON, &type) == -1);  // no buffers
  CHECK(errno == EINVAL);
  v4l2_requestbuffers req{};
  req.count = 4;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  REQUIRE(dev.Ioctl(fd, VIDIOC_REQBUFS, &req) == 0);
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  CHECK(dev.Ioctl(fd, VIDIOC_S_FMT, &fmt) == -1);  // buffers allocated
  CHECK(errno == EBUSY);
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  CHECK(dev.Ioctl(fd, VIDIOC_DQBUF, &b) == -1);  // not streaming
  CHECK(errno == EINVAL);
  b.index = 0;
  REQUIRE(dev.Ioctl(fd, VIDIOC_QBUF, &b) == 0);
  CHECK(dev.Ioctl(fd, VIDIOC_QBUF, &b) == -1);  // already queued
  CHECK(errno == EINVAL);
  REQUIRE(dev.Ioctl(fd, VIDIOC_STREAMON, &type) == 0);
  CHECK(dev.Ioctl(fd, VIDIOC_REQBUFS, &req) == -1);  // streaming
  CHECK(errno == EBUSY);
  CHECK(dev.Ioctl(fd, VIDIOC_DQBUF, &b) == -1);  // no frame due yet (non-blocking)
  CHECK(errno == EAGAIN);
  dev.Close(fd);
}

}  // namespace
}  // namespace stagecap

namespace stagecap {
namespace {

TEST_CASE(
    "fault with V4L2 fakes: one of four cameras unplugged and replugged, the others lose nothing") {
  std::vector<std::shared_ptr<FakeV4l2Device>> devs;
  std::vector<GroupCamera> cams;
  for (int i = 0; i < 4; ++i) {
    FakeV4l2Device::Settings s;
    s.path = "/dev/video-fake" + std::to_string(i);
    s.sizes = {{160, 120}};
    devs.push_back(std::make_shared<FakeV4l2Device>(s));
    GroupCamera g;
    g.device = std::make_unique<V4l2Camera>("usb_" + std::to_string(i), s.path, devs.back());
    g.config.width = 160;
    g.config.height = 120;
    g.config.pixel_format = PixelFormat::kYuyv;
    g.config.fps = 30;
    g.config.num_buffers = 8;
    g.config.loss_timeout_s = 0.5;
    cams.push_back(std::move(g));
  }
  CameraGroupOptions o;
  o.sync.fps = 30;
  o.reconnect_interval_s = 0.2;
  CameraGroup group(std::move(cams), o);
  struct Summary {
    std::vector<ViewStatus> status;
    std::vector<std::int64_t> ids;
  };
  std::mutex m;
  std::vector<Summary> sets;
  std::atomic<bool> done{false};
  std::thread consumer([&] {
    while (!done.load()) {
      auto fs = group.sync().Pop(20'000'000);
      if (!fs) continue;
      Summary s;
      s.status = fs->status;
      for (const auto& v : fs->views) s.ids.push_back(v ? v->meta.frame_id : -1);
      std::lock_guard lock(m);
      sets.push_back(std::move(s));
    }
  });
  REQUIRE(group.Start().empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  devs[2]->Unplug();
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  CHECK(group.status()[2].status == GroupCameraStatus::kLost);
  devs[2]->Replug();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  const auto status = group.status();
  group.Stop();
  group.sync().Flush();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  done = true;
  consumer.join();
  while (auto fs = group.sync().Pop(0)) {
    Summary s;
    s.status = fs->status;
    for (const auto& v : fs->views) s.ids.push_back(v ? v->meta.frame_id : -1);
    sets.push_back(std::move(s));
  }
  CHECK(status[2].status == GroupCameraStatus::kStreaming);
  CHECK(status[2].reconnects == 1);
  int without2 = 0, lost2 = 0, complete_after = 0, holes = 0;
  bool seen_gap = false;
  std::vector<std::vector<std::int64_t>> ids(4);
  for (const auto& s : sets) {
    const bool others_started = s.status[0] != ViewStatus::kLost &&
                                s.status[1] != ViewStatus::kLost &&
                                s.status[3] != ViewStatus::kLost;
    if (s.status[2] != ViewStatus::kPresent && others_started) {
      ++without2;
      lost2 += s.status[2] == ViewStatus::kLost;
      seen_gap = true;
      holes += s.status[0] != ViewStatus::kPresent || s.status[1] != ViewStatus::kPresent ||
               s.status[3] != ViewStatus::kPresent;
    } else if (seen_gap && s.status[2] == ViewStatus::kPresent && others_started) {
      ++complete_after;
    }
    for (int c = 0; c < 4; ++c)
      if (s.ids[c] >= 0) ids[c].push_back(s.ids[c]);
  }
  CHECK(without2 >= 15);  // >= 0.5 s at 30 fps
  // Survivors fill those framesets (a starved fake device may skip ahead in
  // time now and then under heavy load: a hole, never a lost frame).
  CHECK(holes <= without2 / 10);
  CHECK(lost2 > 0);
  CHECK(complete_after >= 10);  // rejoined
  const auto st = group.sync().stats();
  for (int c : {0, 1, 3}) {
    INFO("survivor " << c);
    CHECK(static_cast<std::int64_t>(ids[c].size()) == group.camera(c).stats().delivered);
    for (std::size_t i = 1; i < ids[c].size(); ++i) CHECK(ids[c][i] == ids[c][i - 1] + 1);
    CHECK(st.cameras[c].late == 0);
  }
  CHECK(st.dropped_overload == 0);
}

}  // namespace
}  // namespace stagecap
