// The real GigE Vision path over loopback: Aravis' fake GigE camera runs as a
// child process (GVCP/GVSP on 127.0.0.1). Includes the fault test: four
// cameras streaming, the GigE one killed mid-stream and restarted.
#include <algorithm>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <catch2/catch.hpp>

#include "acquisition/aravis_camera.h"
#include "acquisition/camera_group.h"
#include "acquisition/fake_gv_process.h"

namespace stagecap {
namespace {

#define REQUIRE_FAKE_GV_BINARY()                                                     \
  if (!FakeGvCameraProcess::FindBinary()) {                                          \
    std::cout << "SKIPPED: " << FakeGvCameraProcess::kBinary                         \
              << " is absent (Debian package aravis-tools, see scripts/setup.sh)\n"; \
    return;                                                                          \
  }

void SleepS(double s) { std::this_thread::sleep_for(std::chrono::milliseconds(int(s * 1000))); }

TEST_CASE("GigE fake over loopback: opened by serial, frames arrive, settings take effect") {
  REQUIRE_FAKE_GV_BINARY();
  FakeGvCameraProcess process;
  process.Start();
  AravisCamera cam("gige_a", "GV01");  // by serial
  cam.Open();
  CHECK(cam.info().id == FakeGvCameraProcess::kDeviceId);
  CHECK(cam.info().protocol == "GigEVision");
  StreamConfig config;
  config.width = 640;
  config.height = 480;
  config.fps = 25;
  config.controls.exposure_us = 4000;
  config.controls.gain_db = 3;
  config.num_buffers = 32;
  cam.Configure(config);
  const CameraControls c = cam.ReadControls();
  CHECK(*c.exposure_us == Approx(4000).margin(1));
  CHECK(*c.gain_db == Approx(3).margin(0.01));
  CHECK(*c.fps == Approx(25).epsilon(0.01));

  std::mutex m;
  std::vector<FrameMetadata> meta;
  cv::Size size;
  cam.Start([&](FramePtr f) {
    std::lock_guard lock(m);
    meta.push_back(f->meta);
    size = f->image.size();
  });
  SleepS(1.6);
  cam.Stop();
  REQUIRE(meta.size() >= 25);  // 40 expected
  CHECK(size == cv::Size(640, 480));
  int ok = 0;
  for (std::size_t i = 1; i < meta.size(); ++i) {
    CHECK(meta[i].frame_id > meta[i - 1].frame_id);
    CHECK(meta[i].device_timestamp_ns > meta[i - 1].device_timestamp_ns);
    ok += meta[i].status == CaptureStatus::kOk;
  }
  CHECK(ok >= static_cast<int>(meta.size() * 9 / 10));
  std::vector<double> d;
  for (std::size_t i = 1; i < meta.size(); ++i)
    d.push_back((meta[i].device_timestamp_ns - meta[i - 1].device_timestamp_ns) * 1e-6);
  std::sort(d.begin(), d.end());
  CHECK(d[d.size() / 2] == Approx(40).margin(4));  // 25 fps
  CHECK(cam.stats().dropped_no_buffer == 0);

  // Software trigger mode is accepted and triggers go through. (Aravis 0.8.26's
  // fake cameras keep free-running in trigger mode, so the frame count per
  // trigger is not checkable here; see the report in docs.)
  config.trigger = TriggerMode::kSoftware;
  cam.Configure(config);
  cam.Start([](FramePtr) {});
  CHECK_NOTHROW(cam.SoftwareTrigger());
  cam.Stop();
  config.trigger = TriggerMode::kFreeRun;
  cam.Configure(config);
  cam.Start([](FramePtr) {});
  CHECK_THROWS_WITH(cam.SoftwareTrigger(),
                    Catch::Contains("gige_a") && Catch::Contains("free_run"));
  cam.Stop();
  cam.Close();

  // Unreachable: the process is gone, opening names the camera.
  process.Kill();
  AravisCamera gone("gige_gone", FakeGvCameraProcess::kDeviceId);
  CHECK_THROWS_WITH(
      gone.Open(), Catch::Contains("gige_gone") && Catch::Contains(FakeGvCameraProcess::kDeviceId));
}

TEST_CASE("fault: one of four cameras disappears and rejoins, the others lose nothing") {
  REQUIRE_FAKE_GV_BINARY();
  auto process = std::make_unique<FakeGvCameraProcess>();
  process->Start();
  const double fps = 20;
  std::vector<GroupCamera> cams;
  for (int i = 0; i < 4; ++i) {
    GroupCamera g;
    const bool gige = i == 3;
    g.device = std::make_unique<AravisCamera>(gige ? "cam_gige" : "cam_fake" + std::to_string(i),
                                              gige ? FakeGvCameraProcess::kDeviceId : "Fake_1");
    g.config.width = 320;
    g.config.height = 240;
    g.config.fps = fps;
    g.config.num_buffers = 32;
    g.config.loss_timeout_s = 0.5;
    cams.push_back(std::move(g));
  }
  CameraGroupOptions options;
  options.sync.fps = fps;
  options.sync.queue_capacity = 8;
  options.reconnect_interval_s = 0.5;
  CameraGroup group(std::move(cams), options);

  std::mutex m;
  // Only metadata is kept: holding the frames would starve the buffer pools.
  struct Summary {
    std::vector<ViewStatus> status;
    std::vector<std::int64_t> ids;
    int present = 0;
    bool complete() const { return present == 4; }
  };
  std::vector<Summary> sets;
  auto summarize = [](const SyncedFrameset& fs) {
    Summary s;
    s.status = fs.status;
    for (const auto& v : fs.views) s.ids.push_back(v ? v->meta.frame_id : -1);
    s.present = fs.num_present();
    return s;
  };
  std::atomic<bool> done{false};
  std::thread consumer([&] {
    while (!done.load()) {
      auto fs = group.sync().Pop(50'000'000);
      if (!fs) continue;
      std::lock_guard lock(m);
      sets.push_back(summarize(*fs));
    }
  });
  // The consumer runs before Start: the fakes stream while the GigE camera is
  // still being discovered.
  REQUIRE(group.Start().empty());
  auto count_complete = [&] {
    std::lock_guard lock(m);
    return std::count_if(sets.begin(), sets.end(), [](const auto& s) { return s.complete(); });
  };
  SleepS(1.5);
  const auto complete_before = count_complete();
  process->Kill();  // the GigE camera disappears
  SleepS(2.0);
  CHECK(group.status()[3].status == GroupCameraStatus::kLost);
  process = std::make_unique<FakeGvCameraProcess>();
  process->Start();  // it comes back
  const TimestampNs end = MonotonicNowNs() + 15 * kNsPerSecond;
  std::int64_t complete_after = 0;
  while (MonotonicNowNs() < end) {
    SleepS(0.25);
    if (group.status()[3].status == GroupCameraStatus::kStreaming &&
        (complete_after = count_complete() - complete_before) > 10)
      break;
  }
  const auto status = group.status();
  group.Stop();
  group.sync().Flush();
  SleepS(0.3);  // the consumer drains the queue
  done = true;
  consumer.join();
  while (auto fs = group.sync().Pop(0)) sets.push_back(summarize(*fs));

  CHECK(complete_before >= 10);
  CHECK(status[3].reconnects == 1);
  CHECK(complete_after > 10);  // rejoined
  // Framesets without the GigE view: marked, with all three survivors present.
  int marked = 0, lost = 0, survivor_holes = 0;
  std::map<int, std::vector<std::int64_t>> ids;
  for (const auto& s : sets) {
    for (int c = 0; c < 3; ++c)
      if (s.ids[c] >= 0) ids[c].push_back(s.ids[c]);
    const bool survivors_started = s.status[0] != ViewStatus::kLost &&
                                   s.status[1] != ViewStatus::kLost &&
                                   s.status[2] != ViewStatus::kLost;
    if (s.status[3] != ViewStatus::kPresent && survivors_started) {
      ++marked;
      lost += s.status[3] == ViewStatus::kLost;
      survivor_holes += s.present != 3;
    }
  }
  CHECK(marked >= static_cast<int>(2 * fps));  // >= 2 s without the camera
  // The survivors fill these framesets. Under heavy CPU load (ctest -j2 next to
  // a build) a Fake camera's own frame timing jitters by more than half a
  // period now and then, which leaves a hole in one frameset and puts the frame
  // in the next: the frame is not lost (checked below), the grouping shifts.
  CHECK(survivor_holes <= marked / 20);
  CHECK(lost > 0);
  // No survivor frame lost: every delivered frame is in a frameset, ids consecutive.
  const auto sync_stats = group.sync().stats();
  for (int c = 0; c < 3; ++c) {
    INFO("survivor " << c);
    CHECK(status[c].stats.dropped_no_buffer == 0);
    CHECK(sync_stats.cameras[c].late == 0);
    CHECK(static_cast<std::int64_t>(ids[c].size()) == group.camera(c).stats().delivered);
    int gaps = 0;
    for (std::size_t i = 1; i < ids[c].size(); ++i) {
      const bool wrap = ids[c][i - 1] == 65535 && ids[c][i] == 1;  // 16-bit GVSP block ids skip 0
      gaps += !wrap && ids[c][i] != ids[c][i - 1] + 1;
    }
    CHECK(gaps == 0);
  }
  CHECK(sync_stats.dropped_overload == 0);
}

}  // namespace
}  // namespace stagecap
