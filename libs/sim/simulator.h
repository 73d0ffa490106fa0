#pragma once
// The studio simulator: renders a scenario (scenario.h) into a session
// (io/session.h) with exact ground truth.
//
// Per frame (time t = frame / fps): the clip is sampled at start_s + speed t
// (DOFs interpolated between clip frames), placed in the room, the actor is
// skinned and rendered with the room into every camera under the lighting of
// time t, then each camera applies its exposure, gain and white balance,
// sRGB encoding and sensor noise. Ground truth: the canonical joints (FK) in
// gt/joints3d.jsonl, their projections with visibility (depth test against
// the rendered depth) in gt/joints2d, the label maps in gt/labels.
// Simulated detections add pixel noise, outliers, left/right swaps and misses,
// with a lower confidence and larger noise where the joint is occluded; all
// random draws come from the scenario seed (per camera and frame streams), so
// a session is reproducible.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "body/actor.h"
#include "io/session.h"
#include "sim/room.h"
#include "sim/scenario.h"

namespace stagecap {

struct SimulationOptions {
  int frames = 0;                           // 0 = the scenario's
  std::int64_t seed = -1;                   // -1 = the scenario's
  VideoCodec codec = VideoCodec::kHuffyuv;  // lossless and fast; kFfv1 is smaller
  bool preview = false;                     // also write preview.png (contact sheet)
  bool Check() const;
};

struct SimulationStats {
  int frames = 0;
  double seconds = 0;
  // Per frame, the mean sRGB colour (R, G, B in [0, 255]) of shirt pixels over all cameras.
  std::vector<Eigen::Vector3d> shirt_rgb;
  std::filesystem::path preview;
};

class Simulator {
 public:
  // Loads the actor and clip, retargets it, builds the room. Throws
  // ConfigError / std::runtime_error naming the file.
  explicit Simulator(const Scenario& scenario);

  const std::vector<Camera>& cameras() const { return cameras_; }
  const Actor& actor() const { return actor_; }
  int num_frames(const SimulationOptions& o) const {
    return o.frames > 0 ? o.frames : scenario_.frames;
  }
  double fps() const { return scenario_.cameras.fps; }

  // The actor's DOFs at session time t (seconds).
  Eigen::VectorXd PoseAt(double t) const;

  // Everything that moves, posed for one session time: the actor (several
  // samples across the shutter with motion blur; the middle one gives labels
  // and depth) and the distractors.
  struct FrameGeometry {
    std::vector<PosedMesh> actor;
    std::vector<PosedMesh> distractors;
  };
  FrameGeometry Geometry(double t) const;

  struct CameraFrame {
    cv::Mat image;   // CV_8UC3 BGR, as written
    cv::Mat labels;  // CV_8U
    cv::Mat depth;   // CV_32F
  };
  // Renders one camera at session time t with the sensor model; `rng_seed`
  // drives the noise.
  CameraFrame Render(int camera, double t, const FrameGeometry& geometry,
                     std::uint64_t rng_seed) const;

  // Camera `camera` of session frame `frame` exactly as Run writes it.
  CameraFrame RenderSessionFrame(int camera, int frame, std::uint64_t seed) const;
  static std::uint64_t NoiseSeed(std::uint64_t seed, int camera, int frame) {
    return seed * 7919 + static_cast<std::uint64_t>(camera) * 104729 +
           static_cast<std::uint64_t>(frame);
  }

  // Writes the whole session. `progress(frame, total)` is called after each frame.
  SimulationStats Run(const std::filesystem::path& out, const SimulationOptions& options,
                      const std::function<void(int, int)>& progress = {});

 private:
  Scenario scenario_;
  Actor actor_;
  std::vector<Camera> cameras_;
  std::vector<Eigen::Vector3d> camera_gain_rgb_;  // gain x white balance x exposure
  std::vector<RoomSurface> room_;
  std::vector<RenderTarget> room_gbuffer_;  // per camera: the static room, shaded per frame
  struct Distractor {
    ScenarioDistractor spec;
    RoomSurface box;               // a box distractor: its mesh at the origin, posed per frame
    std::unique_ptr<Actor> actor;  // bystander
    std::vector<Eigen::VectorXd> poses;
    double frame_time_s = 0;
    MeshView View(const PosedMesh& posed) const;
  };
  std::vector<std::unique_ptr<Distractor>> distractors_;
  std::vector<Eigen::VectorXd> clip_poses_;
  double clip_frame_time_s_ = 0;
  Eigen::Vector2d place_offset_ = Eigen::Vector2d::Zero();
};

// The contact sheet: rows = frames, columns = cameras, each downscaled to
// `cell_width` pixels wide.
cv::Mat ContactSheet(SessionReader& session, const std::vector<std::int64_t>& frames,
                     int cell_width = 320);

// The ground-truth DOFs Run writes (`<session>/gt/dofs.jsonl`, one
// {"frame", "dofs"} line per frame). Throws std::runtime_error naming the
// file (and line) when it is missing, malformed or has fewer than
// `min_frames` lines.
std::vector<Eigen::VectorXd> ReadGroundTruthDofs(const std::filesystem::path& session_dir,
                                                 std::int64_t min_frames = 1);

}  // namespace stagecap
