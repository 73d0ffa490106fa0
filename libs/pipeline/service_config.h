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
//              external_timeout_ms: 50,  # how long a view waits for its external detection
//              max_in_flight: 2, when_behind: drop|wait, drop_after_ms: 100, rounds: 2, iterations:
//              25, detection_offsets: ../config/detection/blazepose_full_offsets.yaml,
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
//   nodes:    # scale-out (docs/service.md "Scale-out"): one file for every node
//     fusion: {endpoint: tcp://127.0.0.1:5570, segment_timeout_ms: 250,
//              node_timeout_s: 1.0, curve_secret_key: Z85, curve_public_key: Z85}
//     capture:
//       - {name: left, cameras: [cam_01, cam_02], frame_buffer: 8}
//   role: single|capture|fusion   # default single (stagecapd --role)
//   node: left                    # a capture node's name (stagecapd --node)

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

// What one stagecapd process does (docs/service.md "Scale-out"): everything
// (single, the default), the cameras of one capture node (acquisition,
// detection, and each view's segmentation given the prediction the fusion
// node sends), or the fusion (the synchronizer over every node's views, the
// tracker, the publishers).
enum class NodeRole { kSingle, kCapture, kFusion };
const char* NodeRoleName(NodeRole r);

struct CaptureNodeConfig {
  std::string name;                  // unique, not "fusion"
  std::vector<std::string> cameras;  // studio camera names, each on one node only
  // Frames held per camera for the fusion node's segmentation requests
  // (8: 267 ms at 30 fps, well past a round trip on a studio network). >= 2.
  int frame_buffer = 8;
};

struct NodesConfig {
  // The fusion node binds it (ROUTER), the capture nodes connect (DEALER).
  std::string endpoint = "tcp://127.0.0.1:5570";
  // How long a round waits for a node's segmentation before its views count
  // as missing (a frame period plus the node's segmentation and the network;
  // the tracker then goes on without them). > 0.
  double segment_timeout_ms = 250;
  // A node that sends nothing for this long is lost (it says Hello every
  // second): its cameras are marked lost until it comes back. > 0.
  double node_timeout_s = 1.5;
  // CURVE: the fusion node's secret key (its config) and public key (the
  // capture nodes'); required when the endpoint is not loopback.
  std::string curve_secret_key, curve_public_key;
  std::vector<CaptureNodeConfig> capture;
  // The capture node hosting `camera`, or null.
  const CaptureNodeConfig* OwnerOf(const std::string& camera) const;
  const CaptureNodeConfig* Find(const std::string& node) const;
};

struct ServiceConfig {
  StudioConfig studio;
  std::optional<std::filesystem::path> replay_session;  // cameras come from it
  std::optional<std::filesystem::path> actor;
  PipelineOptions pipeline;
  DetectionSource detections = DetectionSource::kSession;
  std::string blazepose_model = "full";
  std::filesystem::path blazepose_model_dir;  // empty: the build's models
  std::string external_endpoint = "tcp://127.0.0.1:5557";
  // How long a view waits for its frame's external detection before it goes
  // on without (ExternalDetectorOptions::timeout_ms), >= 0.
  int external_timeout_ms = 50;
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
  NodeRole role = NodeRole::kSingle;
  std::string node;                  // role kCapture: its name in nodes.capture
  std::optional<NodesConfig> nodes;  // nodes:; required for the capture and fusion roles
};

// Sets the process's role (stagecapd --role/--node; empty keeps the file's)
// and checks it against `nodes`: ConfigError naming the file and what is
// wrong (no nodes section, an unknown node, a camera on no node, a method
// the fusion node cannot run).
void SetNodeRole(ServiceConfig& config, const std::string& role, const std::string& node,
                 const std::string& source);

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
