#pragma once
// Scenario files of the studio simulator (YAML, `stagecap_scenario: 1`;
// config/scenarios/ has the built-in ones, compiled in). Every key is checked:
// an unknown key is an error naming its path. Units: metres, seconds,
// degrees, linear RGB in [0, 1]. See docs/simulator.md for the full layout.

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "body/render.h"
#include "core/camera.h"

namespace stagecap {

struct ScenarioCameras {
  int count = 4;
  // Ring layout (used unless `calibration` is set).
  double radius_m = 3.5, height_m = 1.6, start_angle_deg = 0;
  Eigen::Vector3d look_at{0, 0, 1.0};
  std::string calibration;  // explicit calibration.toml instead of the ring
  int width = 640, height = 480;
  double fps = 30;
  double hfov_deg = 60;
  std::array<double, 5> distortion{};
  double gain_spread = 0.0;           // per-camera gain ~ U(1 - s, 1 + s)
  double white_balance_spread = 0.0;  // per-channel ~ U(1 - s, 1 + s)
  double exposure = 1.0;
  double timestamp_jitter_ms = 0.0;  // Gaussian sigma on written timestamps
};

struct ScenarioMotion {
  std::string bvh;
  std::string joint_map = "auto";
  double scale = 0;    // metres per BVH unit for the root; 0 = from leg length
  double start_s = 0;  // clip time of frame 0
  double speed = 1.0;  // clip seconds per session second
  bool center = true;  // centre the session's pelvis path (bounding box) on (place_x, place_y)
  double place_x = 0, place_y = 0, yaw_deg = 0;
};

struct LightKey {
  // Overrides per light (by index); unset fields keep the base values.
  std::optional<Eigen::Vector3d> color, position, direction;
  std::optional<double> intensity;
};

// Each attribute (ambient, per light colour / position / direction /
// intensity) follows the keys that set it: linear between keys, held after
// the last, stepping at keys with `switch: true`; before its first key it
// keeps the base value (fading from it from t = 0 when that key fades).
struct LightingKeyframe {
  double t = 0;
  bool step = false;  // `switch: true`: jump to this state at t instead of fading
  std::optional<Eigen::Vector3d> ambient;
  std::vector<LightKey> lights;
};

struct ScenarioLighting {
  Lighting base;
  std::vector<LightingKeyframe> keyframes;  // sorted by t
  double flicker_hz = 0, flicker_depth = 0;
  int flicker_light = -1;  // -1: all lights and ambient
  // The lighting at session time t (seconds).
  Lighting At(double t) const;
};

struct SurfaceSpec {
  std::string pattern = "plain";  // plain | tiles | clutter | image
  Eigen::Vector3d color{0.5, 0.5, 0.5};
  double tile_m = 0.5;
  std::string image;  // pattern image: path of a PNG/JPG
};

struct ScenarioRoom {
  Eigen::Vector3d size_m{9, 9, 3.2};
  SurfaceSpec floor, walls;
};

// Things that move in the background (label 0): boxes on circular paths, or
// bystanders (a second generated actor playing a clip).
struct ScenarioDistractor {
  std::string type = "box";  // box | bystander
  Eigen::Vector3d size_m{0.4, 0.4, 0.8};
  SurfaceSpec surface;  // box texture
  Eigen::Vector3d center{2.5, 0, 0};
  double radius_m = 0.0, period_s = 8.0, phase_deg = 0.0;  // circular path around center
  std::string bvh;  // bystander clip (default: the main clip)
  // Its joint map: a built-in name, a YAML file or "auto"; empty: the main
  // motion's joint_map when the bystander plays the main clip, else "auto".
  std::string joint_map;
  double start_s = 0;
  std::string colors = "shirt=#2f8f3f,trousers=#3a3a3a";  // bystander clothes
};

struct ScenarioMotionBlur {
  int samples = 1;       // 1 = off
  double shutter = 0.5;  // exposure as a fraction of the frame period, (0, 1]
};

struct ScenarioNoise {
  double read_sigma_dn = 0;  // Gaussian read noise, 8-bit digital numbers
  double shot_gain = 0;      // shot noise variance = shot_gain x signal (DN)
};

struct ScenarioDetections {
  double sigma_px = 2.0;
  double outlier_prob = 0.0;  // a joint lands anywhere in the person's box
  double swap_prob = 0.0;     // left/right swapped for a whole frame and camera
  double miss_prob = 0.0;     // a joint is not reported
  double occluded_sigma_scale = 2.0;
  double occluded_confidence = 0.35;
  // Stretches where the detector loses joints in some views (motion blur,
  // clothing it misreads, a prop in front): no detection of `joints` (empty
  // = all) in `cameras` (indices; empty = all) for frames with time in
  // [from_s, to_s).
  struct Dropout {
    std::vector<int> cameras;
    std::vector<std::string> joints;
    double from_s = 0, to_s = 0;
  };
  std::vector<Dropout> dropouts;
};

struct Scenario {
  std::string name, description, source;
  int frames = 300;
  std::uint64_t seed = 1;
  ScenarioCameras cameras;
  std::string actor = "default";  // "default", an actor.yaml, or (with makehuman) unused
  std::string actor_makehuman;    // a MakeHuman export folder, imported at start
  std::string actor_colors;
  ScenarioMotion motion;
  ScenarioLighting lighting;
  ScenarioRoom room;
  std::vector<ScenarioDistractor> distractors;
  ScenarioMotionBlur motion_blur;
  ScenarioNoise noise;
  ScenarioDetections detections;
};

// `name_or_path`: a built-in name (BuiltinScenarioNames: config/scenarios/*.yaml) or a
// YAML file. Throws ConfigError naming the file, key path and line; missing
// BVH / image / calibration files are reported with their path.
Scenario LoadScenario(const std::string& name_or_path);
Scenario ParseScenario(const std::string& yaml_text, const std::string& source);
std::vector<std::string> BuiltinScenarioNames();

}  // namespace stagecap
