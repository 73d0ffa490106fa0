// bench_service: the capture service end to end, in-process — throughput and
// capture->publish latency of stagecapd replaying a session (4 views 640x480
// for the default scenarios), per method and pacing, with CPU use.
//
//   bench_service --session DIR [--methods bt,bt_det,full] [--pacing max,30,60]
//                 [--max-in-flight 2]
//
// Pacings: "max" replays as fast as the pipeline takes frames (consumer
// pacing, nothing dropped: the throughput ceiling); "30" / "60" replay in
// real time at that rate (recorded pacing, speed = rate / session fps),
// dropping whole framesets when the pipeline is behind, as live cameras do.
// Latency = publish time - arrival of the frameset's first view on the host.
// CPU = process CPU seconds / wall seconds (2.0 = both cores of this machine).
#include <atomic>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <optional>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include "core/malloc_tuning.h"
#include "io/session.h"
#include "core/logging.h"
#include "pipeline/capture_service.h"
#include "pipeline/subscriber.h"
// Last: httplib.h brings resolv.h, whose `_res` macro breaks Eigen's headers.
#include <httplib.h>

namespace {

using namespace stagecap;

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');)
    if (!t.empty()) out.push_back(t);
  return out;
}

// Clients of the web monitor as the page behaves: read /events and, on
// every "thumbs" event, fetch each view's thumbnail and label overlay.
// Optionally one more that opens /events and never reads.
class MonitorLoad {
 public:
  MonitorLoad(int port, int clients, bool stalled) : port_(port) {
    if (port <= 0) return;
    for (int i = 0; i < clients; ++i) threads_.emplace_back([this] { Client(); });
    if (stalled) {
      stalled_ = socket(AF_INET, SOCK_STREAM, 0);
      int small = 1024;
      setsockopt(stalled_, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
      sockaddr_in addr{};
      addr.sin_family = AF_INET;
      addr.sin_port = htons(static_cast<std::uint16_t>(port));
      addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      const std::string get = "GET /events HTTP/1.1\r\nHost: x\r\n\r\n";
      if (connect(stalled_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
          write(stalled_, get.data(), get.size()) != static_cast<ssize_t>(get.size()))
        fmt::print(stderr, "bench_service: the stalled monitor client could not connect\n");
    }
  }
  // Stops the clients; their bytes per second over `seconds`.
  std::string Stop(double seconds) {
    if (port_ <= 0) return "";
    done_ = true;
    for (auto& t : threads_) t.join();
    if (stalled_ >= 0) close(stalled_);
    if (threads_.empty()) return "on, no client";
    return fmt::format("{} client(s){}, {:.1f} kB/s each (events {:.1f} kB/s, images {:.1f} kB/s), "
                       "{:.1f} thumbnail sets/s",
                       threads_.size(), stalled_ >= 0 ? " + 1 stalled" : "",
                       (events_ + images_) / 1e3 / seconds / threads_.size(),
                       events_ / 1e3 / seconds / threads_.size(),
                       images_ / 1e3 / seconds / threads_.size(),
                       thumb_sets_ / seconds / threads_.size());
  }

 private:
  void Client() {
    httplib::Client events("127.0.0.1", port_), images("127.0.0.1", port_);
    std::string buffer;
    events.Get("/events", [&](const char* data, size_t n) {
      events_ += static_cast<std::int64_t>(n);
      buffer.append(data, n);
      for (size_t at; (at = buffer.find("event: thumbs\ndata: ")) != std::string::npos;) {
        const size_t end = buffer.find('\n', at + 20);
        if (end == std::string::npos) break;
        const auto t = nlohmann::json::parse(buffer.substr(at + 20, end - at - 20), nullptr, false);
        buffer.erase(0, end);
        if (t.is_discarded()) continue;
        ++thumb_sets_;
        for (size_t v = 0; v < t["labels"].size(); ++v) {
          if (auto r = images.Get(fmt::format("/thumb/{}.jpg", v)))
            images_ += static_cast<std::int64_t>(r->body.size());
          if (t["labels"][v].get<bool>())
            if (auto r = images.Get(fmt::format("/labels/{}.png", v)))
              images_ += static_cast<std::int64_t>(r->body.size());
        }
      }
      if (buffer.size() > (1 << 20)) buffer.clear();
      return !done_.load();
    });
  }
  int port_ = 0, stalled_ = -1;
  std::vector<std::thread> threads_;
  std::atomic<bool> done_{false};
  std::atomic<std::int64_t> events_{0}, images_{0}, thumb_sets_{0};
};

double streaming_wall_of(double wall, const CaptureService& service) {
  return std::max(1e-3, wall - service.status().streaming_after_s);
}

}  // namespace

int main(int argc, char** argv) {
  stagecap::TuneMallocForFrames(/*frame_buffers=*/false);  // as stagecapd
  CLI::App app{"bench_service: stagecapd throughput and latency on a replayed session"};
  std::string session, methods = "bt,bt_det,full", pacings = "max,30,60";
  int max_in_flight = 2;
  double drop_after_ms = -1;
  bool stalled = false, decode = false, no_smoothing = false, stalled_monitor = false;
  int monitor_clients = -1;
  std::string detections = "session";
  double detection_budget_ms = -1;
  app.add_option("--session", session, "Session to replay")->required();
  app.add_option("--methods", methods, "Comma-separated: bt, bt_det, full")->capture_default_str();
  app.add_option("--pacing", pacings, "Comma-separated: max, or a frame rate")
      ->capture_default_str();
  app.add_option("--max-in-flight", max_in_flight, "Framesets in the graph")->capture_default_str();
  app.add_option("--drop-after-ms", drop_after_ms,
                 "Paced runs: how long a frameset may wait for a free token before it is dropped "
                 "(default: the service's)");
  app.add_option("--detections", detections,
                 "session (the session's detections/) | lite | full (in-process BlazePose, the "
                 "detection schedule's budget = one frame)")
      ->check(CLI::IsMember({"session", "lite", "full"}))
      ->capture_default_str();
  app.add_option("--detection-budget", detection_budget_ms,
                 "ms per view and frame the in-process detector may take before the schedule "
                 "thins it (default: one frame)");
  double stale_confidence = PipelineOptions{}.stale_confidence;
  app.add_option("--stale-confidence", stale_confidence,
                 "confidence factor per frame of age of a reused detection")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 1.0));
  app.add_flag("--decode", decode,
               "Decode the session's video while replaying (default: decoded into memory first, "
               "as live cameras deliver finished frames)");
  bool no_warm_up = false;
  app.add_flag("--no-warm-up", no_warm_up,
               "Start without the tracker's synthetic warm-up frame (PipelineOptions::warm_up)");
  app.add_flag("--no-smoothing", no_smoothing,
               "Publish the tracker's poses unfiltered (smoothing.enabled: false); by default "
               "they are smoothed with one frame of look-ahead, as stagecapd does");
  app.add_option("--monitor-clients", monitor_clients,
                 "Turn the web monitor on with this many clients that read its events and "
                 "fetch every thumbnail and label overlay, as the page does (0: on, nobody "
                 "watching; default: off)");
  app.add_flag("--stalled-monitor-client", stalled_monitor,
               "Also open a monitor event stream that never reads (needs --monitor-clients)");
  app.add_flag("--stalled-subscriber", stalled,
               "Also connect a subscriber that never reads (must not change the figures)");
  CLI11_PARSE(app, argc, argv);
  stagecap::SetLogLevel(spdlog::level::warn);

  SessionReader reader(session);
  const double session_fps = reader.info().fps;
  const auto& cams = reader.cameras();
  fmt::print("session {}: {} frames, {} views {}x{}, {:.0f} fps; {} hardware threads\n", session,
             reader.num_frames(), cams.size(), cams[0].width, cams[0].height, session_fps,
             std::thread::hardware_concurrency());
  fmt::print("{:<7} {:<7} {:>8} {:>8} {:>9} {:>8} {:>10} {:>10} {:>6}  {}\n", "method", "pacing",
             "frames", "dropped", "msg/s", "wall s", "lat p50 ms", "lat p99 ms", "CPU",
             "per frame: det / seg / SoG / opt / tracker ms");
  int port = 27755;
  for (const std::string& method : Split(methods)) {
    for (const std::string& pacing : Split(pacings)) {
      ServiceConfig c;
      ReplayOptions ro;
      if (pacing == "max") {
        ro.pacing = ReplayPacing::kConsumer;
        c.pipeline.when_behind = WhenBehind::kWait;
      } else {
        ro.pacing = ReplayPacing::kRecorded;
        ro.speed = std::stod(pacing) / session_fps;
        c.pipeline.when_behind = WhenBehind::kDrop;
      }
      ro.preload = !decode;
      c.smoothing_enabled = !no_smoothing;
      UseReplaySession(c, session, ro);
      c.studio.group.sync.fps = session_fps;
      c.pipeline.tracker.method = ParseTrackingMethod(method);
      if (detections != "session") {
        c.detections = DetectionSource::kBlazePose;
        c.blazepose_model = detections;
        c.pipeline.detection_budget_ms =
            detection_budget_ms >= 0 ? detection_budget_ms : 1000.0 / session_fps;
        c.pipeline.stale_confidence = stale_confidence;
      }
      c.pipeline.max_in_flight = max_in_flight;
      c.pipeline.warm_up = !no_warm_up;
      if (drop_after_ms >= 0) c.pipeline.drop_after_ms = drop_after_ms;
      c.publish.endpoint = fmt::format("tcp://127.0.0.1:{}", port++);
      c.control.endpoint.clear();
      c.status_interval_s = 1e6;
      if (monitor_clients >= 0) {
        c.monitor = MonitorOptions{};
        c.monitor->listen = "127.0.0.1:0";
      }
      CaptureService service(std::move(c));
      MonitorLoad load(service.monitor_port(), std::max(0, monitor_clients), stalled_monitor);
      SubscriberOptions so;
      so.endpoint = service.publish_endpoint();
      SkeletonSubscriber sub(so);  // a live consumer, as in a studio
      std::optional<SkeletonSubscriber> dead;
      if (stalled) {
        SubscriberOptions dso = so;
        dso.receive_hwm = 1;
        dead.emplace(dso);  // connected, never read
      }
      std::atomic<bool> stop{false}, done{false};
      std::int64_t received = 0;
      std::vector<std::pair<double, std::int64_t>> frame_latency;  // (ms, frame) as received
      std::thread reader_thread([&] {
        while (!done.load())
          if (auto m = sub.Receive(50); m && m->has_frame()) {
            ++received;
            frame_latency.emplace_back(m->frame().latency_ms(), m->frame().frame());
          }
      });
      rusage r0{}, r1{};
      getrusage(RUSAGE_SELF, &r0);
      const auto t0 = std::chrono::steady_clock::now();
      service.Run(stop);
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      getrusage(RUSAGE_SELF, &r1);
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      done.store(true);
      reader_thread.join();
      const std::string monitor_note = load.Stop(streaming_wall_of(wall, service));
      auto secs = [](const rusage& u) {
        return u.ru_utime.tv_sec + u.ru_stime.tv_sec +
               1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
      };
      const ServiceStatus s = service.status();
      // From the moment the cameras streamed: opening them (a preload
      // decodes the whole session) is not the pipeline's time.
      const double streaming_wall = std::max(1e-3, wall - s.streaming_after_s);
      const double streaming_cpu = secs(r1) - std::max(secs(r0), s.cpu_at_streaming_s);
      fmt::print(
          "{:<7} {:<7} {:>8} {:>8} {:>9.2f} {:>8.1f} {:>10.1f} {:>10.1f} {:>6.2f}  {:.0f} / {:.0f} "
          "/ "
          "{:.1f} / {:.0f} / {:.0f}  (subscriber got {}; sync: {} incomplete, {} late){}\n",
          method, pacing, s.published, s.dropped + s.sync_dropped, s.published / streaming_wall,
          streaming_wall, s.latency.p50_ms, s.latency.p99_ms, streaming_cpu / streaming_wall,
          s.mean_detection_ms, s.mean_segmentation_ms, s.mean_image_sog_ms, s.mean_optimisation_ms,
          s.mean_tracker_ms, received, s.sync_incomplete, s.sync_late,
          s.detector_runs > 0
              ? fmt::format("; detector runs {}, reused {}, mean age {:.1f} frames",
                            s.detector_runs, s.detections_reused, s.mean_detection_age_frames)
              : "");
      if (!monitor_note.empty()) fmt::print("        monitor: {}\n", monitor_note);
      // The start-up's share of the tail: the same percentiles over the frames
      // after the first second of the stream (the first frame starts the
      // track, and the few behind it wait for it).
      if (!frame_latency.empty()) {
        std::int64_t first = frame_latency.front().second;
        for (const auto& fl : frame_latency) first = std::min(first, fl.second);
        std::vector<double> steady;
        for (const auto& [ms, frame] : frame_latency)
          if (frame >= first + static_cast<std::int64_t>(std::lround(session_fps))) steady.push_back(ms);
        std::sort(steady.begin(), steady.end());
        auto pct = [&](double q) {
          return steady.empty() ? 0.0 : steady[std::min(steady.size() - 1,
                                                        static_cast<size_t>(q * steady.size()))];
        };
        fmt::print("        after the first second ({} frames): latency p50 {:.1f} ms, p99 {:.1f} ms\n",
                   steady.size(), pct(0.5), pct(0.99));
      }
      // Where the tail of the latency is: the slowest frames as the subscriber saw them.
      std::sort(frame_latency.rbegin(), frame_latency.rend());
      std::string slowest;
      for (size_t i = 0; i < std::min<size_t>(5, frame_latency.size()); ++i)
        slowest += fmt::format("{}frame {} {:.0f} ms", i ? ", " : "", frame_latency[i].second,
                               frame_latency[i].first);
      if (!slowest.empty()) fmt::print("        slowest: {}\n", slowest);
      std::fflush(stdout);
    }
  }
  return 0;
}
