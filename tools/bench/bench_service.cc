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
#include <chrono>
#include <optional>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include "io/session.h"
#include "pipeline/capture_service.h"
#include "pipeline/subscriber.h"

namespace {

using namespace stagecap;

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');)
    if (!t.empty()) out.push_back(t);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_service: stagecapd throughput and latency on a replayed session"};
  std::string session, methods = "bt,bt_det,full", pacings = "max,30,60";
  int max_in_flight = 2;
  bool stalled = false, decode = false, no_smoothing = false;
  std::string detections = "session";
  double detection_budget_ms = -1;
  app.add_option("--session", session, "Session to replay")->required();
  app.add_option("--methods", methods, "Comma-separated: bt, bt_det, full")->capture_default_str();
  app.add_option("--pacing", pacings, "Comma-separated: max, or a frame rate")
      ->capture_default_str();
  app.add_option("--max-in-flight", max_in_flight, "Framesets in the graph")->capture_default_str();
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
  app.add_flag("--no-smoothing", no_smoothing,
               "Publish the tracker's poses unfiltered (smoothing.enabled: false); by default "
               "they are smoothed with one frame of look-ahead, as stagecapd does");
  app.add_flag("--stalled-subscriber", stalled,
               "Also connect a subscriber that never reads (must not change the figures)");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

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
      c.publish.endpoint = fmt::format("tcp://127.0.0.1:{}", port++);
      c.control.endpoint.clear();
      c.status_interval_s = 1e6;
      CaptureService service(std::move(c));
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
      std::thread reader_thread([&] {
        while (!done.load())
          if (auto m = sub.Receive(50); m && m->has_frame()) ++received;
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
      std::fflush(stdout);
    }
  }
  return 0;
}
