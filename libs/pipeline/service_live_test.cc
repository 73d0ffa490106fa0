// CaptureService with live cameras: Aravis' in-process Fake cameras, and the
// fake GigE camera over loopback (a child process) killed mid-stream.
#include <chrono>
#include <iostream>
#include <thread>

#include <catch2/catch.hpp>
#include <unistd.h>

#include "acquisition/fake_gv_process.h"
#include "io/session.h"
#include "pipeline/capture_service.h"
#include "pipeline/control.h"
#include "pipeline/subscriber.h"

namespace stagecap {
namespace {

struct Received {
  int frames = 0, with_header = 0;
  std::vector<std::int64_t> lost_views;  // per camera: frames where it was lost/missing
  std::int64_t last_dropped = 0;
};

// Runs the service for `seconds` while a subscriber counts; `during(t)` is
// called from the test thread every 100 ms with the elapsed time.
Received RunFor(const std::string& yaml, double seconds, ServiceStatus* final_status,
                const std::function<void(double)>& during = {}) {
  ServiceConfig config = ParseServiceConfig(yaml, "live_test.yaml", "/tmp");
  CaptureService service(std::move(config));
  SubscriberOptions so;
  so.endpoint = service.publish_endpoint();
  SkeletonSubscriber sub(so);
  std::atomic<bool> stop{false};
  int code = -1;
  std::thread run([&] { code = service.Run(stop); });
  Received r;
  const auto t0 = std::chrono::steady_clock::now();
  auto next = t0;
  for (;;) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t >= seconds) break;
    if (std::chrono::steady_clock::now() >= next) {
      if (during) during(t);
      next += std::chrono::milliseconds(100);
    }
    if (auto m = sub.Receive(20); m && m->has_frame()) {
      ++r.frames;
      r.with_header += sub.header().has_value();
      r.lost_views.resize(m->frame().views_size());
      for (int v = 0; v < m->frame().views_size(); ++v)
        r.lost_views[v] += m->frame().views(v).status() != stream::v1::VIEW_STATUS_PRESENT;
      r.last_dropped = m->frame().dropped_framesets();
    }
  }
  stop.store(true);
  run.join();
  // What was published after we stopped looking.
  while (auto m = sub.Receive(300)) r.frames += m->has_frame();
  CHECK(code == 0);
  *final_status = service.status();
  return r;
}

const char* kFake4 = R"(
studio: {name: fake4}
sync: {policy: timestamp, fps: 30}
defaults: {format: Mono8, width: 640, height: 480, fps: 30, buffers: 16}
cameras:
  - {name: cam_01, backend: aravis, id: Fake_1}
  - {name: cam_02, backend: aravis, id: Fake_1}
  - {name: cam_03, backend: aravis, id: Fake_1}
  - {name: cam_04, backend: aravis, id: Fake_1}
pipeline: {method: full, detections: none}
publish: {endpoint: 'tcp://127.0.0.1:*'}
control: {endpoint: 'tcp://127.0.0.1:*'}
status_interval_s: 1
)";

TEST_CASE("4 Aravis fake cameras: one message per frameset, or counted as dropped",
          "[service][live]") {
  ServiceStatus s;
  const Received r = RunFor(kFake4, 4.0, &s);
  std::cout << "fake4: framesets " << s.framesets << ", published " << s.published << ", dropped "
            << s.dropped << ", received " << r.frames << "\n";
  REQUIRE(s.cameras.size() == 4);
  CHECK(s.framesets > 30);  // 30 fps for ~4 s, minus start-up
  CHECK(s.published + s.dropped == s.framesets);
  // A subscriber that was there from the start misses at most the first few
  // (ZeroMQ's subscription takes a moment to reach the publisher).
  CHECK(r.frames <= s.published);
  CHECK(r.frames >= s.published - 10);
  // The header reaches a new subscriber with its first frames (XPUB): at
  // most a frame or two can overtake it.
  CHECK(r.with_header >= r.frames - 2);
  // Fake cameras show no person: the tracker reports searching, never silence.
  CHECK(s.searching == s.published);
}

TEST_CASE("GigE camera killed mid-stream: the stream goes on from the others",
          "[service][live][gige]") {
  if (!FakeGvCameraProcess::FindBinary()) {
    std::cout << "SKIPPED: arv-fake-gv-camera-0.8 not installed (aravis-tools)\n";
    return;
  }
  FakeGvCameraProcess gv;
  gv.Start();
  const std::string yaml = R"(
studio: {name: gige_kill}
sync: {policy: timestamp, fps: 30}
defaults: {format: Mono8, width: 640, height: 480, fps: 30, buffers: 16, loss_timeout_s: 0.5}
reconnect_interval_s: 60
cameras:
  - {name: cam_01, backend: aravis, id: Aravis-Fake-GV01}
  - {name: cam_02, backend: aravis, id: Fake_1}
  - {name: cam_03, backend: aravis, id: Fake_1}
pipeline: {method: full, detections: none}
publish: {endpoint: 'tcp://127.0.0.1:*'}
control: {endpoint: ''}
status_interval_s: 1
)";
  ServiceStatus s;
  bool killed = false;
  const Received r = RunFor(yaml, 6.0, &s, [&](double t) {
    if (t > 2.5 && !killed) {
      gv.Kill();
      killed = true;
    }
  });
  REQUIRE(killed);
  REQUIRE(r.lost_views.size() == 3);  // (empty when nothing was received)
  std::cout << "gige kill: framesets " << s.framesets << ", published " << s.published
            << ", received " << r.frames << ", views lost per camera " << r.lost_views[0] << " "
            << r.lost_views[1] << " " << r.lost_views[2] << "\n";
  CHECK(s.framesets > 100);                      // ~6 s at 30 fps: the stream did not stop
  CHECK(r.lost_views[0] > 30);                   // the killed camera's views are marked
  CHECK(r.lost_views[1] < r.lost_views[0] / 4);  // the others keep delivering
  CHECK(r.lost_views[2] < r.lost_views[0] / 4);
  CHECK(s.cameras[0].status != GroupCameraStatus::kStreaming);
  CHECK(s.published + s.dropped == s.framesets);
}

TEST_CASE("control: record while tracking, reset, and malformed requests", "[service][live]") {
  ServiceConfig config = ParseServiceConfig(kFake4, "live_test.yaml", "/tmp");
  CaptureService service(std::move(config));
  std::atomic<bool> stop{false};
  int code = -1;
  std::thread run([&] { code = service.Run(stop); });
  const std::string ctl = service.control_endpoint();
  REQUIRE_FALSE(ctl.empty());
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("stagecap_ctl_rec_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto reply = ControlRequest(ctl, {{"command", "start_recording"}, {"dir", dir.string()}});
  CHECK(reply["ok"] == true);
  // A second start is refused while recording; garbage gets an error reply.
  CHECK(ControlRequest(ctl, {{"command", "start_recording"}, {"dir", "/tmp/x"}})["ok"] == false);
  CHECK(ControlRequest(ctl, nlohmann::json("{not json"))["ok"] == false);
  CHECK(ControlRequest(ctl, {{"command", "reset"}})["ok"] == true);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  reply = ControlRequest(ctl, {{"command", "status"}});
  CHECK(reply["status"]["recording"] == true);
  CHECK(reply["status"]["cameras"].size() == 4);
  reply = ControlRequest(ctl, {{"command", "stop_recording"}});
  REQUIRE(reply["ok"] == true);
  const std::int64_t frames = reply["frames"].get<std::int64_t>();
  CHECK(frames > 20);                                                          // ~1.5 s at 30 fps
  CHECK(ControlRequest(ctl, {{"command", "stop_recording"}})["ok"] == false);  // not recording
  CHECK(ControlRequest(ctl, {{"command", "shutdown"}})["ok"] == true);
  run.join();  // "shutdown" stops Run like SIGTERM
  CHECK(code == 0);
  // The recording is a session that opens, with every frameset written.
  SessionReader session(dir);
  CHECK(session.num_frames() == frames);
  CHECK(session.cameras().size() == 4);
  CHECK_FALSE(session.ReadFrame(3, frames - 1).empty());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace stagecap
