// Aravis backend against the in-process Fake interface (no network).
#include "acquisition/aravis_camera.h"

#include <algorithm>
#include <mutex>
#include <set>
#include <thread>

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

struct Seen {
  std::vector<FrameMetadata> meta;
  std::set<const uchar*> storage;
  cv::Size size;
};

Seen Stream(AravisCamera& cam, double seconds) {
  auto mutex = std::make_shared<std::mutex>();
  auto seen = std::make_shared<Seen>();
  auto held = std::make_shared<std::vector<FramePtr>>();
  cam.Start([=](FramePtr f) {
    std::lock_guard lock(*mutex);
    seen->meta.push_back(f->meta);
    seen->storage.insert(f->image.data);
    seen->size = f->image.size();
    held->push_back(std::move(f));
    if (held->size() > 4) held->erase(held->begin());
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(seconds * 1000)));
  cam.Stop();
  std::lock_guard lock(*mutex);
  return *seen;
}

double MedianIntervalMs(const std::vector<FrameMetadata>& m) {
  std::vector<double> d;
  for (std::size_t i = 1; i < m.size(); ++i)
    d.push_back((m[i].device_timestamp_ns - m[i - 1].device_timestamp_ns) * 1e-6);
  std::sort(d.begin(), d.end());
  return d.empty() ? 0 : d[d.size() / 2];
}

TEST_CASE("Fake camera streams increasing ids and timestamps, settings take effect") {
  AravisCamera cam("fake_a", "Fake_1");
  CHECK(cam.state() == CameraState::kAvailable);
  cam.Open();
  CHECK(cam.info().protocol == "Fake");
  StreamConfig config;
  config.width = 320;
  config.height = 240;
  config.pixel_format = PixelFormat::kMono8;
  config.fps = 50;
  config.num_buffers = 8;
  config.controls.exposure_us = 1500;
  config.controls.gain_db = 2;
  cam.Configure(config);
  CHECK(cam.state() == CameraState::kConfigured);
  const CameraControls c = cam.ReadControls();
  CHECK(*c.exposure_us == Approx(1500).margin(1));
  CHECK(*c.gain_db == Approx(2).margin(0.01));
  CHECK(*c.fps == Approx(50).epsilon(0.01));

  const Seen s = Stream(cam, 0.8);
  CHECK(cam.state() == CameraState::kConfigured);
  REQUIRE(s.meta.size() >= 20);  // 40 expected
  CHECK(s.size == cv::Size(320, 240));
  for (std::size_t i = 1; i < s.meta.size(); ++i) {
    CHECK(s.meta[i].frame_id > s.meta[i - 1].frame_id);
    CHECK(s.meta[i].device_timestamp_ns > s.meta[i - 1].device_timestamp_ns);
    CHECK(s.meta[i].host_timestamp_ns >= s.meta[i - 1].host_timestamp_ns);
    CHECK(s.meta[i].status == CaptureStatus::kOk);
  }
  CHECK(MedianIntervalMs(s.meta) == Approx(20).margin(3));
  CHECK(static_cast<int>(s.storage.size()) <= config.num_buffers);  // recycled, not allocated

  // A new frame rate while configured: the intervals follow.
  CameraControls slower;
  slower.fps = 20;
  cam.SetControls(slower);
  const Seen s2 = Stream(cam, 0.6);
  REQUIRE(s2.meta.size() >= 6);
  CHECK(MedianIntervalMs(s2.meta) == Approx(50).margin(5));
  cam.Close();
  CHECK(cam.state() == CameraState::kAvailable);
}

TEST_CASE("Fake camera: Bayer and RGB transports arrive as BGR of the configured ROI") {
  for (PixelFormat f : {PixelFormat::kBayerRg8, PixelFormat::kRgb8}) {
    INFO(PixelFormatName(f));
    AravisCamera cam("fake_fmt", "Fake_1");
    cam.Open();
    StreamConfig config;
    config.width = 256;
    config.height = 128;
    config.offset_x = 16;
    config.offset_y = 8;
    config.pixel_format = f;
    config.fps = 50;
    config.num_buffers = 4;
    cam.Configure(config);
    const Seen s = Stream(cam, 0.3);
    REQUIRE(!s.meta.empty());
    CHECK(s.size == cv::Size(256, 128));
    CHECK(s.meta.back().status == CaptureStatus::kOk);
  }
}

TEST_CASE("Aravis errors name the camera: unknown id, unsupported format, wrong state") {
  AravisCamera unknown("cam_missing", "Nope-123456");
  try {
    unknown.Open();
    FAIL("opened a camera that does not exist");
  } catch (const CameraError& e) {
    const std::string m = e.what();
    CHECK(m.find("cam_missing") != std::string::npos);
    CHECK(m.find("Nope-123456") != std::string::npos);
  }
  CHECK(unknown.state() == CameraState::kAvailable);

  AravisCamera cam("cam_fmt", "Fake_1");
  CHECK_THROWS_AS(cam.Start([](FramePtr) {}), CameraError);  // not configured
  cam.Open();
  StreamConfig config;
  config.pixel_format = PixelFormat::kMjpeg;
  try {
    cam.Configure(config);
    FAIL("configured an unsupported pixel format");
  } catch (const CameraError& e) {
    const std::string m = e.what();
    CHECK(m.find("cam_fmt") != std::string::npos);
    CHECK(m.find("MJPEG not supported") != std::string::npos);
    CHECK(m.find("Mono8") != std::string::npos);  // lists what is supported
  }
  CHECK(cam.state() == CameraState::kOpened);
  config.pixel_format = PixelFormat::kMono8;
  config.controls.exposure_us = 1e12;
  CHECK_THROWS_WITH(cam.Configure(config), Catch::Contains("exposure_us"));
}

}  // namespace
}  // namespace stagecap
