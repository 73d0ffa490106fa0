#pragma once
// stagecapd's configuration (YAML): a studio config (acquisition/studio_config.h:
// studio, calibration, sync, defaults, cameras, recording, reconnect_interval_s)
// plus the service's own sections. Read strictly: unknown keys and bad values
// are ConfigError naming the file, key and line. Paths are relative to the
// file. See config/replay-demo.yaml and config/studio-gige-4cams.yaml.
//
//   replay:   {session: DIR, pacing: recorded|consumer, speed: 1.0, loop: false,
//              preload: false, preload_max_mb: 2048}
//             # instead of `cameras`: every camera of the session, its
//             # calibration, fps and actor
//   actor:    actor/actor.yaml        # default: the replayed session's actor,
//                                     # else the generated default actor
//   pipeline: {method: full, detections: session|blazepose|external|none,
//              model: full, model_dir: DIR, external_endpoint: tcp://127.0.0.1:5557,
//              max_in_flight: 2, when_behind: drop|wait, drop_after_ms: 100, rounds: 2, iterations: 25,
//              detection_offsets: ../config/detection/blazepose_full_offsets.yaml,
//              detection_budget_ms: <1 frame period for blazepose, else 0 = every frame>,
//              stale_confidence: 0.7}    # per frame of a reused detection's age
//   publish:  {endpoint: tcp://127.0.0.1:5555, topic: <actor name>, send_hwm: 100,
//              header_interval_s: 1, curve_secret_key: Z85,
//              vmc: {host: 127.0.0.1, port: 39539, rate_hz: 0}}  # VMC (OSC/UDP) for
//                                     # animation tools; absent: none; rate 0 = every frame
//   smoothing: {enabled: true, lag_frames: 1, max_gap_s: 0.5,
//               root_position|torso|head|arms|hands|legs|feet:
//                 {accel_sigma: ..., measurement_sigma: ...}}
//             # the published poses' filter (tracking/pose_filter.h): on by
//             # default; lag_frames 1 publishes each frame with the next
//   control:  {endpoint: tcp://127.0.0.1:5556}     # "" disables
//   monitor:  {listen: 127.0.0.1:8080, token: T, thumbnail_fps: 5, thumbnail_width: 320,
//              jpeg_quality: 70, frame_rate_hz: 15, recordings_dir: recordings}
//             # the web monitor (monitor.h); absent: none; a non-loopback
//             # listen address requires the token
//   status_interval_s: 5
//   exit_at_end: true        # a replay without loop ends the daemon (exit 0)
//   replay: {..., start_delay_s: 0.5}  # subscribers connect before the first frame

#include <filesystem>
#include <optional>
#include <string>

#include "acquisition/studio_config.h"
#include "pipeline/control.h"
#include "pipeline/monitor.h"
#include "pipeline/pipeline.h"
#include "pipeline/publisher.h"
#include "pipeline/vmc_sender.h"
#include "tracking/pose_filter.h"

namespace stagecap {

enum class DetectionSource { kSession, kBlazePose, kExternal, kNone };

struct ServiceConfig {
  StudioConfig studio;
  std::optional<std::filesystem::path> replay_session;  // cameras come from it
  std::optional<std::filesystem::path> actor;
  PipelineOptions pipeline;
  DetectionSource detections = DetectionSource::kSession;
  std::string blazepose_model = "full";
  std::filesystem::path blazepose_model_dir;  // empty: the build's models
  std::string external_endpoint = "tcp://127.0.0.1:5557";
  PublisherOptions publish;
  std::string topic;  // empty: the actor's name
  std::optional<VmcOptions> vmc;  // publish.vmc; none when absent
  bool smoothing_enabled = true;
  PoseFilterOptions smoothing;
  ControlOptions control;
  std::optional<MonitorOptions> monitor;  // monitor:; none when absent
  double status_interval_s = 5;
  bool exit_at_end = true;
  // A replay's cameras start this long after the publisher binds, so that
  // subscribers already waiting for it have (re)connected and get the first
  // frame (ZeroMQ retries a connect every 100 ms; a PUB socket drops what
  // it sends before a subscriber is there). Live cameras start at once. >= 0.
  double replay_start_delay_s = 0.5;
};

// replay_session: replay this session instead of the config's cameras or
// replay.session (stagecapd --replay); the replay section's pacing, speed and
// loop still apply.
ServiceConfig LoadServiceConfig(const std::filesystem::path& path,
                                const std::optional<std::filesystem::path>& replay_session = {});
ServiceConfig ParseServiceConfig(const std::string& yaml, const std::string& source,
                                 const std::filesystem::path& base_dir,
                                 const std::optional<std::filesystem::path>& replay_session = {});

// Makes `config` replay `session` (cameras, calibration, fps from the
// session; pacing etc. from `replay`; consumer pacing also sets
// pipeline.when_behind to wait). Throws std::runtime_error naming the
// session when it cannot be read.
void UseReplaySession(ServiceConfig& config, const std::filesystem::path& session,
                      const ReplayOptions& replay);

}  // namespace stagecap
