#pragma once
// Studio configuration (YAML, config/studio_*.yaml): the cameras, the sync
// policy, buffers and recording settings. Read strictly (core/yaml_map.h):
// unknown keys, bad values and duplicate names are ConfigError naming the
// file, the key and the line.
//
//   studio: {name: main_stage}
//   calibration: calib/stage.toml      # optional, relative to the file; names
//                                      # must match the cameras' calibration names
//   sync: {policy: timestamp, fps: 30, tolerance_periods: 0.5,
//          deadline_periods: 8, queue_capacity: 8, max_pending: 16}
//   reconnect_interval_s: 1
//   recording: {codec: huffyuv, writer_queue: 16, checkpoint_s: 1}
//   defaults: {format: Mono8, width: 640, height: 480, fps: 30, buffers: 32}
//   cameras:
//     - {name: cam_01, backend: aravis, id: Fake_1}
//     - {name: cam_02, backend: aravis, id: "GV01", format: BayerRG8,
//        exposure_us: 8000, gain_db: 0, trigger: hardware, trigger_line: Line0}
//     - {name: cam_03, backend: v4l2, id: /dev/video0, format: YUYV}
//     - {name: cam_04, backend: replay, session: sessions/take1, id: cam_01,
//        pacing: recorded, loop: true}
//
// `name` is the camera's calibration name; `id` the backend's device id
// (Aravis id or serial, V4L2 device path, or the session's camera name).

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "acquisition/camera_device.h"
#include "acquisition/camera_group.h"
#include "acquisition/replay_camera.h"
#include "core/camera.h"
#include "core/yaml_map.h"
#include "io/session.h"

namespace stagecap {

struct CameraConfig {
  std::string name;
  std::string backend;  // aravis | v4l2 | replay
  std::string id;
  std::filesystem::path session;  // replay
  ReplayOptions replay;
  StreamConfig stream;
};

struct RecordingConfig {
  VideoCodec codec = VideoCodec::kHuffyuv;
  int writer_queue = 16;    // frames per camera waiting for the encoder (< buffers)
  double checkpoint_s = 1;  // session.yaml is rewritten this often
};

struct StudioConfig {
  std::string name = "studio";
  std::filesystem::path source;  // the file it was read from
  std::optional<std::filesystem::path> calibration;
  CameraGroupOptions group;
  RecordingConfig recording;
  std::vector<CameraConfig> cameras;
};

StudioConfig LoadStudioConfig(const std::filesystem::path& path);
StudioConfig ParseStudioConfig(const std::string& yaml, const std::string& source,
                               const std::filesystem::path& base_dir = {});
// The studio keys of a larger document (e.g. stagecapd's config, which adds
// its own sections): reads them from `root` but leaves root.Finish() to the
// caller. require_cameras = false allows an empty camera list (the caller
// supplies cameras, e.g. from a session to replay).
StudioConfig ReadStudioConfig(YamlMap& root, const std::string& source,
                              const std::filesystem::path& base_dir, bool require_cameras);

// A device for each camera of the config (not opened). Throws ConfigError for
// an unknown backend.
std::unique_ptr<CameraDevice> MakeCameraDevice(const CameraConfig& camera);
std::vector<GroupCamera> MakeGroupCameras(const StudioConfig& config);

// The calibrated cameras for a session: from `calibration` when given (every
// configured camera must be in it, with the configured size), else nominal
// pinholes (focal length = width, principal point at the centre, identity pose).
std::vector<Camera> StudioCameras(const StudioConfig& config);

}  // namespace stagecap
