// Replay backend, studio config and the recorder (record -> replay round trip,
// kill -9 during a recording).
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include <catch2/catch.hpp>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include "acquisition/aravis_camera.h"
#include "acquisition/recorder.h"
#include "acquisition/replay_camera.h"
#include "acquisition/studio_config.h"
#include "core/yaml_map.h"
#include "support/shared_data.h"

extern char** environ;

namespace stagecap {
namespace {

cv::Mat Pattern(int camera, int frame) {
  cv::Mat m(120, 160, CV_8UC3);
  m.forEach<cv::Vec3b>([&](cv::Vec3b& p, const int* pos) {
    p = cv::Vec3b(static_cast<uchar>(pos[1] + frame), static_cast<uchar>(pos[0] * 2),
                  static_cast<uchar>(camera * 100 + frame));
  });
  return m;
}

std::vector<Camera> SmallCameras(int n) {
  std::vector<Camera> cams;
  for (int c = 0; c < n; ++c) {
    Camera k;
    k.name = "cam_0" + std::to_string(c + 1);
    k.width = 160;
    k.height = 120;
    k.fx = k.fy = 160;
    k.cx = 79.5;
    k.cy = 59.5;
    cams.push_back(k);
  }
  return cams;
}

// 2 cameras, 20 frames at 30 fps; camera 1 is 2 ms late; frame 7 of camera 1 missing.
std::filesystem::path MakeSession(const std::string& name) {
  const auto dir = testing::MakeTempDir(name);
  SessionInfo info;
  info.name = name;
  info.fps = 30;
  info.codec = VideoCodec::kHuffyuv;
  SessionWriter w(dir, info, SmallCameras(2));
  for (int f = 0; f < 20; ++f)
    for (int c = 0; c < 2; ++c) {
      const bool missing = c == 1 && f == 7;
      w.WriteFrame(c, f, FrameTimestampNs(f, 30) + c * 2'000'000,
                   missing ? cv::Mat::zeros(120, 160, CV_8UC3) : Pattern(c, f),
                   missing ? FrameStatus::kMissing : FrameStatus::kOk);
    }
  w.Close();
  return dir;
}

StreamConfig Small() {
  StreamConfig s;
  s.width = 160;
  s.height = 120;
  s.num_buffers = 8;
  return s;
}

struct Got {
  std::mutex m;
  std::vector<FrameMetadata> meta;
  std::vector<bool> same_image;
};

TEST_CASE("replay paced at the recorded timestamps delivers the recorded frames") {
  const bool preload = GENERATE(false, true);  // decoded as it goes, or all at Open
  INFO("preload " << preload);
  const auto dir = MakeSession(preload ? "replay_paced_preload" : "replay_paced");
  ReplayOptions o;
  o.preload = preload;
  ReplayCamera cam("cam_02", dir, "", o);
  cam.Open();
  cam.Configure(Small());
  // The callback only keeps the frames (it runs on the replay's thread: slow
  // work here would make the replay late); they are compared after Stop.
  std::mutex m;
  std::vector<FrameMetadata> meta;
  std::vector<cv::Mat> images;
  const TimestampNs start = MonotonicNowNs();
  cam.Start([&](FramePtr f) {
    std::lock_guard lock(m);
    meta.push_back(f->meta);
    images.push_back(f->image.clone());
  });
  while (!cam.finished() && MonotonicNowNs() - start < 10 * kNsPerSecond)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const double elapsed = NsToSeconds(MonotonicNowNs() - start);
  cam.Stop();
  REQUIRE(meta.size() == 19);  // frame 7 was missing: not delivered
  CHECK(elapsed > 0.55);       // 19 periods of 33 ms, paced
  for (std::size_t i = 0; i < meta.size(); ++i) {
    cv::Mat diff;
    cv::absdiff(images[i], Pattern(1, static_cast<int>(meta[i].frame_id)), diff);
    CHECK(cv::countNonZero(diff.reshape(1)) == 0);  // lossless and the right frame
    CHECK(meta[i].frame_id != 7);
    const std::int64_t f = meta[i].frame_id;
    CHECK(meta[i].device_timestamp_ns - meta[0].device_timestamp_ns ==
          FrameTimestampNs(f, 30) - FrameTimestampNs(0, 30));
    // Paced: no frame arrives before its recorded time after Start (a late
    // one, on a loaded or sanitizer-slowed machine, is caught up, not early).
    INFO("frame " << f);
    CHECK(meta[i].host_timestamp_ns - start >=
          meta[i].device_timestamp_ns - meta[0].device_timestamp_ns - 10'000'000);
  }
  // On an idle machine the arrivals follow the recorded spacing.
  if (NsToSeconds(meta.back().host_timestamp_ns - meta.front().host_timestamp_ns) <
      19.0 / 30 - 0.05)
    WARN("arrivals compressed by a late start: this machine or build is slow");
}

TEST_CASE("replay as fast as the consumer, looping, with increasing ids and timestamps") {
  const auto dir = MakeSession("replay_fast");
  ReplayOptions o;
  o.pacing = ReplayPacing::kConsumer;
  o.loop = true;
  ReplayCamera cam("cam_01", dir, "", o);
  cam.Open();
  cam.Configure(Small());
  Got got;
  cam.Start([&](FramePtr f) {
    std::lock_guard lock(got.m);
    got.meta.push_back(f->meta);
  });
  const TimestampNs start = MonotonicNowNs();
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::lock_guard lock(got.m);
    if (got.meta.size() >= 50 || MonotonicNowNs() - start > 5 * kNsPerSecond) break;
  }
  const double elapsed = NsToSeconds(MonotonicNowNs() - start);
  cam.Stop();
  REQUIRE(got.meta.size() >= 50);  // more than two loops of 20
  CHECK(elapsed < 50.0 / 30);      // faster than real time
  for (std::size_t i = 1; i < got.meta.size(); ++i) {
    CHECK(got.meta[i].frame_id == got.meta[i - 1].frame_id + 1);
    CHECK(got.meta[i].device_timestamp_ns > got.meta[i - 1].device_timestamp_ns);
  }
}

TEST_CASE("camera state machine: only the documented transitions, errors name both states") {
  const auto dir = MakeSession("state_machine");
  ReplayCamera cam("cam_01", dir, "");
  CHECK_THROWS_WITH(cam.Configure(Small()),
                    Catch::Contains("cam_01") &&
                        Catch::Contains("needs state opened or configured") &&
                        Catch::Contains("available"));
  CHECK_THROWS_WITH(cam.Stop(), Catch::Contains("needs state streaming"));
  cam.Open();
  CHECK_THROWS_WITH(cam.Open(), Catch::Contains("needs state available, camera is opened"));
  CHECK_THROWS_WITH(cam.Start([](FramePtr) {}), Catch::Contains("needs state configured"));
  cam.Configure(Small());
  cam.Configure(Small());  // reconfiguring is allowed
  cam.Start([](FramePtr) {});
  CHECK(cam.state() == CameraState::kStreaming);
  CHECK_THROWS_WITH(cam.Configure(Small()), Catch::Contains("camera is streaming"));
  CHECK_THROWS_WITH(cam.SoftwareTrigger(), Catch::Contains("needs trigger mode software"));
  cam.Close();  // stops first
  CHECK(cam.state() == CameraState::kAvailable);
  cam.Close();  // idempotent
  StreamConfig bad = Small();
  bad.num_buffers = 1;
  cam.Open();
  CHECK_THROWS_WITH(cam.Configure(bad),
                    Catch::Contains("cam_01") && Catch::Contains("num_buffers"));
}

TEST_CASE("replay errors: unknown session camera, wrong size") {
  const auto dir = MakeSession("replay_errors");
  ReplayCamera cam("cam_09", dir, "");
  CHECK_THROWS_WITH(cam.Open(), Catch::Contains("cam_09") && Catch::Contains("cam_01, cam_02"));
  ReplayCamera ok("cam_01", dir, "");
  ok.Open();
  StreamConfig s = Small();
  s.width = 640;
  CHECK_THROWS_WITH(ok.Configure(s), Catch::Contains("cam_01") && Catch::Contains("160x120"));
  ReplayOptions small;  // 20 frames of 160 x 120 need 1.1 MB
  small.preload = true;
  small.preload_max_mb = 0.5;
  ReplayCamera big("cam_01", dir, "", small);
  CHECK_THROWS_WITH(big.Open(), Catch::Contains("preload_max_mb") && Catch::Contains("cam_01"));
}

TEST_CASE("studio config: strict keys, defaults, per-camera settings, clear errors") {
  const std::string yaml = R"(
studio: {name: test_stage}
sync: {policy: frame_id, fps: 60, tolerance_periods: 0.4}
recording: {codec: ffv1, writer_queue: 8}
defaults: {width: 320, height: 240, buffers: 16}
cameras:
  - {name: cam_01, backend: aravis, id: Fake_1, format: BayerRG8, exposure_us: 5000}
  - {name: cam_02, backend: v4l2, id: /dev/video0, format: YUYV, width: 640, height: 480}
  - {name: cam_03, backend: replay, session: take1, pacing: consumer, loop: true}
)";
  const StudioConfig c = ParseStudioConfig(yaml, "studio.yaml", "/data");
  CHECK(c.name == "test_stage");
  CHECK(c.group.sync.policy == SyncPolicy::kFrameId);
  CHECK(c.group.sync.fps == 60);
  CHECK(c.recording.codec == VideoCodec::kFfv1);
  REQUIRE(c.cameras.size() == 3);
  CHECK(c.cameras[0].stream.pixel_format == PixelFormat::kBayerRg8);
  CHECK(c.cameras[0].stream.width == 320);
  CHECK(c.cameras[0].stream.fps == 60);  // from sync.fps
  CHECK(c.cameras[0].stream.num_buffers == 16);
  CHECK(*c.cameras[0].stream.controls.exposure_us == 5000);
  CHECK_FALSE(c.cameras[1].stream.controls.exposure_us);
  CHECK(c.cameras[1].stream.width == 640);
  CHECK(c.cameras[2].id == "cam_03");
  CHECK(c.cameras[2].session == std::filesystem::path("/data/take1"));
  CHECK(c.cameras[2].replay.loop);
  const auto cams = StudioCameras(c);
  CHECK(cams[1].width == 640);
  CHECK(cams[1].name == "cam_02");

  auto error = [](const std::string& y) {
    try {
      ParseStudioConfig(y, "s.yaml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(error("cameras:\n  - {name: a, backend: aravis, id: x, fromat: Mono8}\n"),
             Catch::Contains("s.yaml:2") && Catch::Contains("fromat"));
  CHECK_THAT(error("cameras:\n  - {name: a, backend: gige, id: x}\n"),
             Catch::Contains("unknown backend 'gige'"));
  CHECK_THAT(error("cameras:\n  - {name: a, backend: aravis, id: x, format: Mono16}\n"),
             Catch::Contains("unknown pixel format 'Mono16'"));
  CHECK_THAT(error("cameras:\n  - {name: a, backend: aravis, id: x}\n  - {name: a, backend: "
                   "aravis, id: y}\n"),
             Catch::Contains("duplicate camera 'a'"));
  CHECK_THAT(error("cameras:\n  - {name: a, backend: aravis, id: x, fps: -3}\n"),
             Catch::Contains("fps"));
  CHECK_THAT(error("sync: {policy: nearest}\ncameras:\n  - {name: a, backend: aravis, id: x}\n"),
             Catch::Contains("unknown policy"));
}

TEST_CASE("a group with a bad camera starts the others, errors name the bad ones") {
  std::vector<GroupCamera> cams;
  auto add = [&](std::unique_ptr<CameraDevice> d, PixelFormat f) {
    GroupCamera g;
    g.device = std::move(d);
    g.config.width = 160;
    g.config.height = 120;
    g.config.pixel_format = f;
    g.config.num_buffers = 8;
    cams.push_back(std::move(g));
  };
  add(std::make_unique<AravisCamera>("good", "Fake_1"), PixelFormat::kMono8);
  add(std::make_unique<AravisCamera>("bad_format", "Fake_1"), PixelFormat::kYuyv);
  add(std::make_unique<AravisCamera>("bad_id", "Fake_77"), PixelFormat::kMono8);
  CameraGroupOptions o;
  o.reconnect = false;
  CameraGroup group(std::move(cams), o);
  const auto errors = group.Start();
  REQUIRE(errors.size() == 2);
  CHECK_THAT(errors[0], Catch::Contains("bad_format") && Catch::Contains("YUYV not supported"));
  CHECK_THAT(errors[1], Catch::Contains("bad_id"));
  int complete = 0, with_lost = 0;
  for (int i = 0; i < 10; ++i) {
    auto fs = group.sync().Pop(kNsPerSecond);
    REQUIRE(fs);
    CHECK(fs->status[0] == ViewStatus::kPresent);
    with_lost += fs->status[1] == ViewStatus::kLost && fs->status[2] == ViewStatus::kLost;
    complete += fs->complete();
  }
  CHECK(with_lost == 10);
  CHECK(complete == 0);
  const auto st = group.status();
  CHECK(st[0].status == GroupCameraStatus::kStreaming);
  CHECK(st[1].status == GroupCameraStatus::kFailed);
  group.Stop();
}

std::vector<GroupCamera> FakeCameras(int n, int width, int height, double fps) {
  std::vector<GroupCamera> cams;
  for (int c = 0; c < n; ++c) {
    GroupCamera g;
    g.device = std::make_unique<AravisCamera>("cam_0" + std::to_string(c + 1), "Fake_1");
    g.config.width = width;
    g.config.height = height;
    g.config.fps = fps;
    g.config.num_buffers = 32;
    cams.push_back(std::move(g));
  }
  return cams;
}

TEST_CASE("record 2 fake cameras, then replay the session in sync") {
  const auto dir = testing::MakeTempDir("record_roundtrip") / "take";
  CameraGroupOptions o;
  o.sync.fps = 30;
  CameraGroup group(FakeCameras(2, 160, 120, 30), o);
  REQUIRE(group.Start().empty());
  SessionInfo info;
  info.name = "roundtrip";
  info.fps = 30;
  info.codec = VideoCodec::kHuffyuv;
  RecorderOptions ro;
  ro.num_frames = 45;
  const RecordingStats st = RecordSession(group, dir, info, SmallCameras(2), ro);
  group.Stop();
  CHECK(st.framesets == 45);
  CHECK(st.written == std::vector<std::int64_t>{45, 45});
  CHECK(st.writer_dropped == std::vector<std::int64_t>{0, 0});
  CHECK(st.camera_dropped == std::vector<std::int64_t>{0, 0});
  CHECK(st.complete >= 43);

  SessionReader reader(dir);
  CHECK(reader.num_frames() == 45);
  for (int c = 0; c < 2; ++c) {
    const auto& idx = reader.index(c);
    // Timestamps from the session start, ~33 ms apart.
    CHECK(NsToSeconds(idx.back().timestamp_ns - idx.front().timestamp_ns) ==
          Approx(44.0 / 30).margin(0.1));
  }
  CHECK(reader.ReadFrame(1, 44).size() == cv::Size(160, 120));
  int recorded_complete = 0;
  for (int f = 0; f < 45; ++f)
    recorded_complete += reader.index(0)[f].status == FrameStatus::kOk &&
                         reader.index(1)[f].status == FrameStatus::kOk;

  // Replay both cameras through the synchronizer: complete framesets again.
  std::vector<GroupCamera> replay;
  ReplayOptions shared;
  shared.epoch = std::make_shared<std::atomic<TimestampNs>>(0);
  shared.preload = true;  // decoding on the fly must not make a slow build's replay late
  for (int c = 0; c < 2; ++c) {
    GroupCamera g;
    g.device = std::make_unique<ReplayCamera>(SmallCameras(2)[c].name, dir, "", shared);
    g.config = Small();
    replay.push_back(std::move(g));
  }
  CameraGroupOptions ro2;
  ro2.sync.fps = 30;
  ro2.reconnect = false;
  CameraGroup rg(std::move(replay), ro2);
  REQUIRE(rg.Start().empty());
  int complete = 0;
  while (auto fs = rg.sync().Pop(kNsPerSecond / 2)) complete += fs->complete();
  rg.Stop();
  CHECK(complete == recorded_complete);  // the same grouping as recorded
}

TEST_CASE("kill -9 during a recording leaves a session that opens") {
  // The recording runs in a fresh process: this test program re-run on this
  // test case with STAGECAP_TEST_RECORD_CHILD naming the take (fork() of a
  // multi-threaded test program is unsafe, and ThreadSanitizer refuses it).
  if (const char* child_dir = std::getenv("STAGECAP_TEST_RECORD_CHILD")) {
    try {
      CameraGroupOptions o;
      o.sync.fps = 30;
      CameraGroup group(FakeCameras(2, 160, 120, 30), o);
      group.Start();
      SessionInfo info;
      info.fps = 30;
      info.codec = VideoCodec::kHuffyuv;
      RecorderOptions ro;
      ro.num_frames = 0;
      ro.checkpoint_s = 0.5;
      ro.checkpoint_lag_s = 1.0;
      RecordSession(group, child_dir, info, SmallCameras(2), ro);  // until killed
    } catch (...) {
    }
    std::_Exit(0);
  }
  const auto dir = testing::MakeTempDir("record_kill") / "take";
  std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::string test_name = "kill -9 during a recording leaves a session that opens";
  std::string child_var = "STAGECAP_TEST_RECORD_CHILD=" + dir.string();
  std::vector<char*> env;
  for (char** e = environ; *e != nullptr; ++e) env.push_back(*e);
  env.push_back(child_var.data());
  env.push_back(nullptr);
  char* argv[] = {self.data(), test_name.data(), nullptr};
  pid_t pid = -1;
  REQUIRE(posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv, env.data()) == 0);
  std::int64_t frames = 0;
  const TimestampNs end = MonotonicNowNs() + 20 * kNsPerSecond;
  while (MonotonicNowNs() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    try {
      frames = YAML::LoadFile((dir / "session.yaml").string())["num_frames"].as<std::int64_t>();
    } catch (const std::exception&) {
      continue;
    }
    if (frames >= 40) break;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // mid-write
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  REQUIRE(WIFSIGNALED(status));
  REQUIRE(frames >= 40);
  SessionReader reader(dir);  // validates videos and indices
  CHECK(reader.num_frames() >= 40);
  for (int c = 0; c < 2; ++c)
    for (std::int64_t f = 0; f < reader.num_frames(); ++f)
      CHECK(reader.ReadFrame(c, f).size() == cv::Size(160, 120));
}

}  // namespace
}  // namespace stagecap
