// Acquisition benchmarks (figures printed, nothing asserted):
//  1. N in-process Aravis Fake cameras (default 4 and 8) at VGA 60 fps into the
//     synchronizer: framesets/s, complete share, drops, arrival -> frameset
//     latency p50/p99 (host time a frame reached the host until the consumer
//     got its frameset), CPU use of the process.
//  2. Aravis' fake GigE camera over loopback (child process) at 1080p, 30 and
//     60 fps: frames/s, statuses, drops, CPU of both processes.
//
//   bench_acquisition [--cameras 4,8] [--fps 60] [--seconds 10] [--no-gige] [--gige-fps 30,60]
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <sys/resource.h>

#include "acquisition/aravis_camera.h"
#include "acquisition/camera_group.h"
#include "acquisition/fake_gv_process.h"
#include "acquisition/recorder.h"
#include "core/logging.h"

namespace stagecap {
namespace {

double CpuSeconds(int who) {
  rusage u{};
  getrusage(who, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec * 1e-6 + u.ru_stime.tv_sec +
         u.ru_stime.tv_usec * 1e-6;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))];
}

std::vector<int> ParseList(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::atoi(item.c_str()));
  return out;
}

void BenchFake(int num_cameras, double fps, double seconds) {
  std::vector<GroupCamera> cams;
  for (int c = 0; c < num_cameras; ++c) {
    GroupCamera g;
    g.device = std::make_unique<AravisCamera>(fmt::format("fake_{}", c), "Fake_1");
    g.config.width = 640;
    g.config.height = 480;
    g.config.fps = fps;
    g.config.num_buffers = 32;
    cams.push_back(std::move(g));
  }
  CameraGroupOptions o;
  o.sync.fps = fps;
  CameraGroup group(std::move(cams), o);
  const auto errors = group.Start();
  for (const auto& e : errors) fmt::print("  camera failed: {}\n", e);
  // Warm-up: let every camera stream and the offset filters settle.
  const TimestampNs warm_end = MonotonicNowNs() + kNsPerSecond;
  while (MonotonicNowNs() < warm_end) group.sync().Pop(50'000'000);
  const auto before = group.sync().stats();
  std::vector<std::int64_t> drops_before;
  for (const auto& s : group.status()) drops_before.push_back(s.stats.dropped_no_buffer);
  const double cpu0 = CpuSeconds(RUSAGE_SELF);
  const TimestampNs t0 = MonotonicNowNs(), end = t0 + SecondsToNs(seconds);
  std::vector<double> latency_ms, last_latency_ms;
  std::int64_t sets = 0, complete = 0;
  while (MonotonicNowNs() < end) {
    auto fs = group.sync().Pop(50'000'000);
    if (!fs) continue;
    const TimestampNs now = MonotonicNowNs();
    ++sets;
    complete += fs->complete();
    TimestampNs last = 0;
    for (const auto& v : fs->views)
      if (v) {
        latency_ms.push_back((now - v->meta.host_timestamp_ns) * 1e-6);
        last = std::max(last, v->meta.host_timestamp_ns);
      }
    if (last > 0) last_latency_ms.push_back((now - last) * 1e-6);
  }
  const double wall = NsToSeconds(MonotonicNowNs() - t0);
  const double cpu = CpuSeconds(RUSAGE_SELF) - cpu0;
  const auto after = group.sync().stats();
  std::int64_t cam_drops = 0, late = 0;
  const auto st = group.status();
  for (int c = 0; c < num_cameras; ++c) {
    cam_drops += st[c].stats.dropped_no_buffer - drops_before[c];
    late += after.cameras[c].late - before.cameras[c].late;
  }
  group.Stop();
  fmt::print(
      "fake x{} VGA Mono8 @ {:.0f} fps, {:.1f} s: {:.2f} framesets/s ({} sets, {:.2f}% complete), "
      "camera drops {}, late {}, sync queue drops {}, arrival->frameset latency p50 {:.2f} ms "
      "p99 {:.2f} ms (from the last view: p50 {:.2f} ms p99 {:.2f} ms), "
      "CPU {:.0f}% of one core, RSS {:.0f} MiB\n",
      num_cameras, fps, wall, sets / wall, sets, 100.0 * complete / std::max<std::int64_t>(1, sets),
      cam_drops, late, after.dropped_overload - before.dropped_overload,
      Percentile(latency_ms, 0.5), Percentile(latency_ms, 0.99), Percentile(last_latency_ms, 0.5),
      Percentile(last_latency_ms, 0.99), 100 * cpu / wall, CurrentRssKb() / 1024.0);
}

void BenchGige(double fps, double seconds) {
  FakeGvCameraProcess process;
  process.Start();
  AravisCamera cam("gige", FakeGvCameraProcess::kDeviceId);
  cam.Open();
  StreamConfig config;
  config.width = 1920;
  config.height = 1080;
  config.fps = fps;
  config.num_buffers = 64;
  cam.Configure(config);
  const double fps_read_back = cam.ReadControls().fps.value_or(0);
  std::mutex m;
  std::vector<FrameMetadata> meta;
  const double cpu0 = CpuSeconds(RUSAGE_SELF);
  const double child0 = CpuSeconds(RUSAGE_CHILDREN);
  cam.Start([&](FramePtr f) {
    std::lock_guard lock(m);
    meta.push_back(f->meta);
  });
  const TimestampNs t0 = MonotonicNowNs();
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(seconds * 1000)));
  cam.Stop();
  const double wall = NsToSeconds(MonotonicNowNs() - t0);
  const double cpu = CpuSeconds(RUSAGE_SELF) - cpu0;
  cam.Close();
  process.Kill();
  const double child = CpuSeconds(RUSAGE_CHILDREN) - child0;
  std::int64_t ok = 0, missing = 0, other = 0, id_gaps = 0;
  for (std::size_t i = 0; i < meta.size(); ++i) {
    ok += meta[i].status == CaptureStatus::kOk;
    missing += meta[i].status == CaptureStatus::kMissingPackets;
    other +=
        meta[i].status != CaptureStatus::kOk && meta[i].status != CaptureStatus::kMissingPackets;
    if (i > 0 && meta[i].frame_id != meta[i - 1].frame_id + 1 &&
        !(meta[i - 1].frame_id == 65535 && meta[i].frame_id == 1))
      id_gaps += 1;
  }
  fmt::print(
      "GigE fake over loopback 1920x1080 Mono8 @ {:.0f} fps (camera reports {:.1f}), {:.1f} s: "
      "{:.2f} frames/s "
      "(expected {:.0f}), ok {}, missing packets {}, other {}, frame-id gaps {}, no-buffer drops "
      "{}, CPU receiver {:.0f}% + fake camera {:.0f}% of one core\n",
      fps, fps_read_back, wall, meta.size() / wall, fps, ok, missing, other, id_gaps,
      cam.stats().dropped_no_buffer, 100 * cpu / wall, 100 * child / wall);
}

}  // namespace
}  // namespace stagecap

int main(int argc, char** argv) {
  std::vector<int> cameras{4, 8}, gige_fps{30, 60};
  double fps = 60, seconds = 10;
  bool gige = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--cameras")
      cameras = stagecap::ParseList(next());
    else if (a == "--fps")
      fps = std::atof(next().c_str());
    else if (a == "--seconds")
      seconds = std::atof(next().c_str());
    else if (a == "--no-gige")
      gige = false;
    else if (a == "--gige-fps")
      gige_fps = stagecap::ParseList(next());
    else {
      std::cerr << "usage: bench_acquisition [--cameras 4,8] [--fps 60] [--seconds 10] [--no-gige] "
                   "[--gige-fps 30,60]\n";
      return 2;
    }
  }
  stagecap::SetLogLevel(spdlog::level::warn);
  for (int n : cameras) stagecap::BenchFake(n, fps, seconds);
  if (gige) {
    if (!stagecap::FakeGvCameraProcess::FindBinary()) {
      std::cout << "GigE: " << stagecap::FakeGvCameraProcess::kBinary << " absent, skipped\n";
    } else {
      for (int f : gige_fps) stagecap::BenchGige(f, seconds);
    }
  }
  return 0;
}
