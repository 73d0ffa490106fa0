// bench_soak: stagecapd for a shooting day's worth of abuse, compressed.
//
//   bench_soak [--minutes 30] [--kill-every-s 60] [--down-s 5] [--record-every-s 300]
//              [--record-for-s 20] [--out DIR] [--stagecapd PATH] [--port 27555]
//
// Runs the real daemon (a child process) on 4 Aravis Fake cameras and the
// fake GigE camera over loopback (arv-fake-gv-camera-0.8, a child process
// too), 640x480 Mono8 at 30 fps, method full (the fakes show no person:
// the tracker searches; what is soaked is acquisition, synchronisation, the
// graph, publishing, control and recording). Meanwhile:
//   - the GigE camera is killed every --kill-every-s and restarted --down-s
//     later; its rejoin time is from the restart (the camera's process
//     spawned) to the first frameset in which its view is present again,
//     split into the camera's own start (until it answers a GVCP discovery,
//     probed every 5 ms) and the daemon's part after that;
//   - one subscriber reads everything (counts framesets, frames where a
//     camera that was never killed is missing, gaps in frame numbers);
//   - one subscriber connects and disconnects every second;
//   - one subscriber connects and never reads;
//   - a control "status" request every second;
//   - a recording every --record-every-s, --record-for-s long; every take is
//     opened with SessionReader at the end (first and last frame decoded).
// Every minute it prints the daemon's RSS, open file descriptors and threads
// (/proc/<pid>), and at the end the growth after the first 5 minutes (or the
// first third of a shorter run), rejoin p50 / max, losses and the takes. It
// measures and prints; the only failures are a daemon or camera that cannot
// start, or a daemon that dies (exit 1).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zmq.hpp>

#include "acquisition/fake_gv_process.h"
#include "core/logging.h"
#include "io/session.h"
#include "pipeline/control.h"
#include "pipeline/subscriber.h"

extern char** environ;

namespace stagecap {
namespace {

namespace fs = std::filesystem;
namespace pb = stream::v1;
using Clock = std::chrono::steady_clock;

// The first moment the fake GigE camera answers a GigE Vision discovery
// (GVCP DISCOVERY_CMD, unicast to 127.0.0.1:3956, asked every 5 ms) before
// `deadline`; nullopt if it never does. Aravis's own discovery waits a fixed
// second for answers, too coarse to time a rejoin by.
std::optional<Clock::time_point> FirstGvcpAnswer(Clock::time_point deadline) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return std::nullopt;
  sockaddr_in camera{};
  camera.sin_family = AF_INET;
  camera.sin_port = htons(3956);
  camera.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  // GVCP header: key 0x42, flags 0x11 (acknowledge, any address), command
  // 0x0002 DISCOVERY_CMD, payload length 0, request id 1.
  const unsigned char discovery[8] = {0x42, 0x11, 0x00, 0x02, 0x00, 0x00, 0x00, 0x01};
  std::optional<Clock::time_point> answered;
  while (!answered && Clock::now() < deadline) {
    (void)::sendto(fd, discovery, sizeof(discovery), 0, reinterpret_cast<sockaddr*>(&camera),
                   sizeof(camera));
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 5) <= 0) continue;
    unsigned char ack[512];
    const ssize_t n = ::recv(fd, ack, sizeof(ack), 0);
    if (n >= 8 && ack[2] == 0x00 && ack[3] == 0x03) answered = Clock::now();  // DISCOVERY_ACK
  }
  ::close(fd);
  return answered;
}

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct ProcessSample {
  double rss_mb = 0;
  int fds = 0, threads = 0;
  bool alive = false;
};

ProcessSample Sample(pid_t pid) {
  ProcessSample s;
  std::ifstream status(fmt::format("/proc/{}/status", pid));
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) s.rss_mb = std::stod(line.substr(6)) / 1024.0;
    if (line.rfind("Threads:", 0) == 0) s.threads = std::stoi(line.substr(8));
    s.alive = true;
  }
  std::error_code ec;
  for (auto it = fs::directory_iterator(fmt::format("/proc/{}/fd", pid), ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    ++s.fds;
  }
  return s;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

struct Args {
  double minutes = 30, kill_every_s = 60, down_s = 5, record_every_s = 300, record_for_s = 20;
  std::string out, stagecapd;
  int port = 27555;
};

// What the reading subscriber saw (guarded by mutex).
struct StreamCounts {
  std::mutex mutex;
  std::int64_t frames = 0, frame_gaps = 0, surviving_missing = 0, last_frame = -1;
  std::int64_t surviving_missing_views = 0;
  std::int64_t dropped_reported = 0;
  pb::ViewStatus gige_status = pb::VIEW_STATUS_PRESENT;
  Clock::time_point gige_back{};  // the GigE view's last return to present
  Clock::time_point last_kill{};
  std::int64_t gige_present = 0;
};

// SIGINT / SIGTERM end the run early: the daemon is shut down, the fake
// camera killed and the figures so far printed.
std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted.store(true); }

int Run(const Args& a) {
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  if (!FakeGvCameraProcess::FindBinary()) {
    fmt::print(stderr, "bench_soak: arv-fake-gv-camera-0.8 not found (aravis-tools)\n");
    return 1;
  }
  const fs::path out = a.out.empty() ? fs::temp_directory_path() / fmt::format("stagecap_soak_{}", getpid())
                                     : fs::path(a.out);
  fs::create_directories(out);
  const std::string publish = fmt::format("tcp://127.0.0.1:{}", a.port);
  const std::string control = fmt::format("tcp://127.0.0.1:{}", a.port + 1);
  const fs::path config = out / "soak.yaml";
  std::ofstream(config) << fmt::format(R"(studio: {{name: soak}}
sync: {{policy: timestamp, fps: 30}}
defaults: {{format: Mono8, width: 640, height: 480, fps: 30, buffers: 16, loss_timeout_s: 0.5}}
reconnect_interval_s: 1
cameras:
  - {{name: cam_01, backend: aravis, id: Fake_1}}
  - {{name: cam_02, backend: aravis, id: Fake_1}}
  - {{name: cam_03, backend: aravis, id: Fake_1}}
  - {{name: cam_04, backend: aravis, id: Fake_1}}
  - {{name: gige_05, backend: aravis, id: {}}}
pipeline: {{method: full, detections: none}}
publish: {{endpoint: '{}'}}
control: {{endpoint: '{}'}}
status_interval_s: 60
)",
                                       FakeGvCameraProcess::kDeviceId, publish, control);
  const int gige_view = 4;

  FakeGvCameraProcess gv;
  gv.Start();

  std::string daemon = a.stagecapd;
  if (daemon.empty()) {
    daemon = (fs::read_symlink("/proc/self/exe").parent_path() / "stagecapd").string();
  }
  const std::string log_path = (out / "stagecapd.log").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<std::string> argv_s = {daemon, "--config", config.string()};
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, daemon.c_str(), &actions, nullptr, argv.data(), environ) != 0) {
    fmt::print(stderr, "bench_soak: cannot start {}\n", daemon);
    return 1;
  }
  posix_spawn_file_actions_destroy(&actions);
  fmt::print("bench_soak: stagecapd pid {} ({}), 4 Fake + 1 fake GigE camera, {:.0f} min, log {}\n",
             pid, daemon, a.minutes, log_path);
  std::fflush(stdout);

  // Wait for the control socket (the daemon is up).
  const auto t0 = Clock::now();
  nlohmann::json status;
  for (;;) {
    try {
      status = ControlRequest(control, {{"command", "status"}}, 500);
      break;
    } catch (const std::exception&) {
      int code = 0;
      if (waitpid(pid, &code, WNOHANG) == pid || Since(t0) > 30) {
        fmt::print(stderr, "bench_soak: stagecapd did not come up (see {})\n", log_path);
        return 1;
      }
    }
  }

  std::atomic<bool> stop{false};
  StreamCounts counts;
  // The reader: everything, in order.
  std::thread reader([&] {
    SubscriberOptions so;
    so.endpoint = publish;
    SkeletonSubscriber sub(so);
    while (!stop.load()) {
      auto m = sub.Receive(100);
      if (!m || !m->has_frame()) continue;
      const pb::SkeletonFrame& f = m->frame();
      std::lock_guard<std::mutex> lock(counts.mutex);
      ++counts.frames;
      if (counts.last_frame >= 0 && f.frame() > counts.last_frame + 1)
        counts.frame_gaps += f.frame() - counts.last_frame - 1;
      counts.last_frame = f.frame();
      counts.dropped_reported = f.dropped_framesets();
      bool missing = false;
      for (int v = 0; v < std::min(f.views_size(), gige_view); ++v) {
        if (f.views(v).status() == pb::VIEW_STATUS_PRESENT) continue;
        missing = true;
        ++counts.surviving_missing_views;
        // Which camera, when, and how long after the last GigE kill.
        fmt::print(stderr, "bench_soak: frame {}: cam_0{} {} ({:.1f} s after the last kill)\n",
                   f.frame(), v + 1, f.views(v).status() == pb::VIEW_STATUS_LOST ? "lost" : "missing",
                   std::chrono::duration<double>(Clock::now() - counts.last_kill).count());
      }
      counts.surviving_missing += missing;
      if (f.views_size() > gige_view && f.views(gige_view).status() != counts.gige_status) {
        counts.gige_status = f.views(gige_view).status();
        if (counts.gige_status == pb::VIEW_STATUS_PRESENT) counts.gige_back = Clock::now();
        if (std::getenv("BENCH_SOAK_TRACE"))
          fmt::print(stderr, "bench_soak: frame {}: GigE view {} ({:.3f} s after the last kill)\n",
                     f.frame(), pb::ViewStatus_Name(counts.gige_status),
                     std::chrono::duration<double>(Clock::now() - counts.last_kill).count());
      }
      if (f.views_size() > gige_view && f.views(gige_view).status() == pb::VIEW_STATUS_PRESENT) {
        ++counts.gige_present;
      }
    }
  });
  // Connects and disconnects every second.
  std::atomic<std::int64_t> churn_connects{0}, churn_frames{0};
  std::thread churn([&] {
    while (!stop.load()) {
      SubscriberOptions so;
      so.endpoint = publish;
      SkeletonSubscriber sub(so);
      ++churn_connects;
      const auto start = Clock::now();
      while (!stop.load() && Since(start) < 1.0) churn_frames += sub.Receive(50).has_value();
    }
  });
  // Never reads.
  zmq::context_t stalled_context;
  zmq::socket_t stalled(stalled_context, zmq::socket_type::sub);
  stalled.set(zmq::sockopt::subscribe, "");
  stalled.set(zmq::sockopt::rcvhwm, 1000);
  stalled.connect(publish);
  // Control every second.
  std::atomic<std::int64_t> control_ok{0}, control_failed{0};
  std::mutex last_status_mutex;
  nlohmann::json last_status;  // the daemon's last status reply
  std::thread poller([&] {
    while (!stop.load()) {
      try {
        const auto asked = Clock::now();
        const nlohmann::json r = ControlRequest(control, {{"command", "status"}}, 2000);
        if (r.value("ok", false)) {
          ++control_ok;
          std::lock_guard<std::mutex> lock(last_status_mutex);
          last_status = r;
        } else {
          ++control_failed;
          fmt::print(stderr, "bench_soak: control status failed after {:.2f} s: {}\n", Since(asked),
                     r.dump());
        }
      } catch (const std::exception& e) {
        ++control_failed;
        fmt::print(stderr, "bench_soak: control status failed: {}\n", e.what());
      }
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
  });

  std::vector<double> rejoin_s, camera_start_s, daemon_rejoin_s;
  std::vector<fs::path> takes;
  std::vector<std::int64_t> take_frames;
  std::vector<ProcessSample> samples;
  std::vector<double> sample_minutes;
  double next_kill = a.kill_every_s, next_record = std::min(30.0, a.record_every_s),
         record_stop = -1, next_sample = 0;
  bool daemon_died = false;
  int kills = 0, rejoin_missed = 0;
  const double total_s = a.minutes * 60;
  auto print_sample = [&](double t) {
    const ProcessSample s = Sample(pid);
    samples.push_back(s);
    sample_minutes.push_back(t / 60);
    std::lock_guard<std::mutex> lock(counts.mutex);
    fmt::print(
        "t {:5.1f} min  rss {:7.1f} MB  fds {:4d}  threads {:3d}  | framesets received {:7d}, "
        "gaps {:4d}, surviving views missing {:4d}, publisher dropped {:4d} | GigE kills {:3d}, "
        "rejoin p50 {:.2f} s max {:.2f} s | subscribers churned {:5d} | control {:5d} ok {:3d} "
        "failed | takes {}\n",
        t / 60, s.rss_mb, s.fds, s.threads, counts.frames, counts.frame_gaps,
        counts.surviving_missing, counts.dropped_reported, kills, Percentile(rejoin_s, 0.5),
        rejoin_s.empty() ? 0.0 : *std::max_element(rejoin_s.begin(), rejoin_s.end()),
        churn_connects.load(), control_ok.load(), control_failed.load(), takes.size());
    std::fflush(stdout);
  };
  const auto start = Clock::now();
  while (true) {
    const double t = Since(start);
    int code = 0;
    if (waitpid(pid, &code, WNOHANG) == pid) {
      fmt::print(stderr, "bench_soak: stagecapd exited at {:.1f} min (status {}); see {}\n", t / 60,
                 code, log_path);
      daemon_died = true;
      pid = -1;
      break;
    }
    if (t >= next_sample) {
      print_sample(t);
      next_sample += 60;
    }
    if (t >= total_s || g_interrupted.load()) break;
    if (t >= next_kill) {
      gv.Kill();
      ++kills;
      {
        std::lock_guard<std::mutex> lock(counts.mutex);
        counts.last_kill = Clock::now();
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(a.down_s));
      const auto back = Clock::now();  // the camera process restarts
      const auto back_wall = std::chrono::system_clock::now();
      std::optional<Clock::time_point> answered;
      std::thread probe([&] { answered = FirstGvcpAnswer(back + std::chrono::seconds(30)); });
      gv.Start();  // returns once Aravis discovers it
      // Its first frame present in the stream after the restart (at most 30 s).
      bool rejoined = false;
      while (Since(back) < 30) {
        {
          std::lock_guard<std::mutex> lock(counts.mutex);
          if (counts.gige_back > back) {
            rejoin_s.push_back(std::chrono::duration<double>(counts.gige_back - back).count());
            rejoined = true;
            break;
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      probe.join();
      if (answered) {
        camera_start_s.push_back(std::chrono::duration<double>(*answered - back).count());
        if (rejoined) daemon_rejoin_s.push_back(rejoin_s.back() - camera_start_s.back());
      }
      const auto back_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                               back_wall.time_since_epoch()).count() % 86'400'000;
      fmt::print(stderr, "bench_soak: GigE restarted at {:02d}:{:02d}:{:02d}.{:03d} UTC: answered "
                 "discovery after {}, back in the stream after {}\n", back_ms / 3'600'000,
                 back_ms / 60'000 % 60, back_ms / 1000 % 60, back_ms % 1000,
                 answered ? fmt::format("{:.3f} s", std::chrono::duration<double>(*answered - back).count()) : "never",
                 rejoined ? fmt::format("{:.3f} s", rejoin_s.back()) : "never");
      rejoin_missed += !rejoined;
      next_kill += a.kill_every_s;
      continue;
    }
    if (record_stop < 0 && t >= next_record && t + a.record_for_s < total_s) {
      const fs::path dir = out / fmt::format("take_{:03d}", takes.size() + 1);
      fs::remove_all(dir);
      try {
        const auto r = ControlRequest(control, {{"command", "start_recording"}, {"dir", dir.string()}}, 5000);
        if (r.value("ok", false)) {
          takes.push_back(dir);
          record_stop = t + a.record_for_s;
        } else {
          fmt::print(stderr, "bench_soak: start_recording: {}\n", r.dump());
        }
      } catch (const std::exception& e) {
        fmt::print(stderr, "bench_soak: start_recording: {}\n", e.what());
      }
      next_record += a.record_every_s;
    }
    if (record_stop >= 0 && t >= record_stop) {
      try {
        const auto r = ControlRequest(control, {{"command", "stop_recording"}}, 30000);
        take_frames.push_back(r.value("frames", std::int64_t{-1}));
      } catch (const std::exception& e) {
        fmt::print(stderr, "bench_soak: stop_recording: {}\n", e.what());
        take_frames.push_back(-1);
      }
      record_stop = -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }

  if (record_stop >= 0 && !daemon_died) {
    try {
      take_frames.push_back(
          ControlRequest(control, {{"command", "stop_recording"}}, 30000).value("frames", std::int64_t{-1}));
    } catch (const std::exception&) {
      take_frames.push_back(-1);
    }
  }
  if (!daemon_died) {
    try {
      ControlRequest(control, {{"command", "shutdown"}}, 5000);
    } catch (const std::exception&) {
      kill(pid, SIGTERM);
    }
    int code = 0;
    waitpid(pid, &code, 0);
  }
  stop.store(true);
  reader.join();
  churn.join();
  poller.join();

  // Every take opens, its first and last frames decode.
  int opened = 0;
  for (size_t k = 0; k < takes.size(); ++k) {
    try {
      SessionReader s(takes[k]);
      if (s.num_frames() > 0) {
        for (int c = 0; c < static_cast<int>(s.cameras().size()); ++c) {
          if (s.index(c)[0].status == FrameStatus::kOk) (void)s.ReadFrame(c, 0);
          if (s.index(c)[s.num_frames() - 1].status == FrameStatus::kOk)
            (void)s.ReadFrame(c, s.num_frames() - 1);
        }
      }
      ++opened;
      fmt::print("take {}: {} framesets ({} reported by stop_recording), opens\n",
                 takes[k].string(), s.num_frames(), k < take_frames.size() ? take_frames[k] : -1);
    } catch (const std::exception& e) {
      fmt::print("take {}: DOES NOT OPEN: {}\n", takes[k].string(), e.what());
    }
  }

  // Growth after the warm-up: 5 minutes, or the first third of a shorter run.
  const double warm_min = std::min(5.0, a.minutes / 3);
  size_t first = 0;
  while (first + 1 < samples.size() && sample_minutes[first] < warm_min) ++first;
  double rss_growth = 0;
  int fds_min = 1 << 30, fds_max = 0, threads_min = 1 << 30, threads_max = 0;
  for (size_t i = first; i < samples.size(); ++i) {
    if (!samples[i].alive) continue;
    fds_min = std::min(fds_min, samples[i].fds);
    fds_max = std::max(fds_max, samples[i].fds);
    threads_min = std::min(threads_min, samples[i].threads);
    threads_max = std::max(threads_max, samples[i].threads);
  }
  if (!samples.empty() && samples[first].rss_mb > 0)
    rss_growth = 100 * (samples.back().rss_mb - samples[first].rss_mb) / samples[first].rss_mb;
  // Single samples move by +-5 % with what is in flight (a take, the
  // tracker's buffers); a leak shows in the medians of the first and last
  // five samples after the warm-up and in the least-squares trend.
  std::vector<double> after_mb, after_min;
  for (size_t i = first; i < samples.size(); ++i) {
    if (!samples[i].alive) continue;
    after_mb.push_back(samples[i].rss_mb);
    after_min.push_back(sample_minutes[i]);
  }
  const size_t window = std::min<size_t>(5, after_mb.size());
  const double rss_head =
      Percentile(std::vector<double>(after_mb.begin(), after_mb.begin() + window), 0.5);
  const double rss_tail =
      Percentile(std::vector<double>(after_mb.end() - window, after_mb.end()), 0.5);
  double trend_mb_per_h = 0;
  if (after_mb.size() >= 2) {
    double mt = 0, mr = 0, stt = 0, str = 0;
    for (size_t i = 0; i < after_mb.size(); ++i) mt += after_min[i], mr += after_mb[i];
    mt /= after_mb.size();
    mr /= after_mb.size();
    for (size_t i = 0; i < after_mb.size(); ++i) {
      stt += (after_min[i] - mt) * (after_min[i] - mt);
      str += (after_min[i] - mt) * (after_mb[i] - mr);
    }
    if (stt > 0) trend_mb_per_h = 60 * str / stt;
  }
  // Missing views of the surviving cameras that the cameras themselves
  // caused: slots a camera delivered no frame for (the synchronizer's
  // per-camera "skipped", from the daemon's last status; Aravis' Fake cameras
  // skip a period when their thread wakes a period late).
  std::int64_t skipped = 0;
  {
    std::lock_guard<std::mutex> lock(last_status_mutex);
    if (last_status.contains("status")) {
      const auto& cams = last_status["status"]["cameras"];
      for (size_t c = 0; c < cams.size() && static_cast<int>(c) < gige_view; ++c)
        skipped += cams[c]["sync"].value("skipped", std::int64_t{0});
    }
  }
  std::lock_guard<std::mutex> lock(counts.mutex);
  fmt::print(
      "soak: {:.1f} min; after {:.1f} min: RSS {:.1f} -> {:.1f} MB ({:+.2f} %; medians of the first "
      "and last {} samples {:.1f} -> {:.1f} MB ({:+.2f} %), trend {:+.1f} MB/h), fds {}..{}, threads "
      "{}..{}; GigE killed {} times, rejoin p50 {:.2f} s, max {:.2f} s from the restart (the "
      "camera's own start until it answers discovery p50 {:.2f} s; the daemon's part, from that "
      "answer to its first frame in the stream, p50 {:.2f} s, max {:.2f} s), {} not back within "
      "30 s; "
      "framesets received {}, frames with a surviving camera missing {} ({} views; slots those "
      "cameras delivered no frame for, by the daemon's count: {}), frame-number gaps {}, "
      "publisher dropped {}; subscribers churned {} ({} frames); control {} ok, {} failed; takes "
      "opened {} of {}; daemon {}\n",
      a.minutes, warm_min, samples.empty() ? 0.0 : samples[first].rss_mb,
      samples.empty() ? 0.0 : samples.back().rss_mb, rss_growth, window, rss_head, rss_tail,
      rss_head > 0 ? 100 * (rss_tail - rss_head) / rss_head : 0.0, trend_mb_per_h, fds_min, fds_max, threads_min,
      threads_max, kills, Percentile(rejoin_s, 0.5),
      rejoin_s.empty() ? 0.0 : *std::max_element(rejoin_s.begin(), rejoin_s.end()),
      Percentile(camera_start_s, 0.5), Percentile(daemon_rejoin_s, 0.5),
      daemon_rejoin_s.empty() ? 0.0 : *std::max_element(daemon_rejoin_s.begin(), daemon_rejoin_s.end()),
      rejoin_missed, counts.frames, counts.surviving_missing, counts.surviving_missing_views, skipped,
      counts.frame_gaps, counts.dropped_reported,
      churn_connects.load(), churn_frames.load(), control_ok.load(), control_failed.load(), opened,
      takes.size(), daemon_died ? "DIED" : "exited cleanly");
  return daemon_died ? 1 : 0;
}

}  // namespace
}  // namespace stagecap

int main(int argc, char** argv) {
  CLI::App app{"bench_soak: stagecapd under camera loss, subscriber churn, control and recording"};
  stagecap::Args a;
  app.add_option("--minutes", a.minutes, "How long")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--kill-every-s", a.kill_every_s, "Kill the GigE camera this often")->capture_default_str();
  app.add_option("--down-s", a.down_s, "... and restart it this much later")->capture_default_str();
  app.add_option("--record-every-s", a.record_every_s, "Start a recording this often")->capture_default_str();
  app.add_option("--record-for-s", a.record_for_s, "... this long")->capture_default_str();
  app.add_option("--out", a.out, "Directory for the config, the daemon's log and the takes");
  app.add_option("--stagecapd", a.stagecapd, "The daemon (default: next to this program)");
  app.add_option("--port", a.port, "Publish port (control: the next one)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  stagecap::SetLogLevel(spdlog::level::warn);
  try {
    return stagecap::Run(a);
  } catch (const std::exception& e) {
    fmt::print(stderr, "bench_soak: {}\n", e.what());
    return 1;
  }
}
