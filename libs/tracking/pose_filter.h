#pragma once
// Causal smoothing of the tracker's output (the published poses), so that a
// character driven live does not shake.
//
// OneEuroFilter: the "1 euro" filter of Casiez et al. 2012 on a vector of any
// size: exponential smoothing whose cut-off rises with the (low-passed)
// speed, cutoff = min_cutoff_hz + beta * |dx/dt|. Slow motion is smoothed
// hard (jitter goes), fast motion passes with little lag. Causal: the output
// at t uses samples up to t only, so it adds no frame of latency; its lag at
// speed is about 1 / (2 pi cutoff) seconds.
//
// PoseFilter: the output filter of the service. Per DOF (radians; metres
// for the root's translation) a constant-velocity Kalman filter, and by
// default a fixed-lag smoother of one frame on top (Rauch-Tung-Striebel,
// one step): the pose of frame t is given out when frame t+1 arrives,
// corrected by it. Filtering the DOFs keeps bone lengths exactly. The
// tracker's error is close to white from frame to frame (its lag-1
// autocorrelation is 0.02-0.17), which no causal filter removes without
// lagging behind the motion, and one frame of look-ahead does
// (docs/service.md, "Output smoothing", has the measurements, the One
// Euro filter's among them). Joints are grouped (root position, torso, head,
// arms, hands, legs, feet), each group with its own noise levels.

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "body/skeleton.h"
#include "core/time.h"

namespace stagecap {

class YamlMap;

struct OneEuroOptions {
  double min_cutoff_hz = 1.0;         // > 0: the cut-off at rest
  double beta = 0.0;                  // >= 0: cut-off increase per unit/s of speed
  double derivative_cutoff_hz = 1.0;  // > 0: low-pass of the speed estimate
  bool Check() const;
};

class OneEuroFilter {
 public:
  explicit OneEuroFilter(const OneEuroOptions& options = {});
  // x: the new sample; dt_s: seconds since the previous one. The first
  // sample after construction or Reset, or a dt_s <= 0, passes unchanged
  // and (re)starts the filter. All samples must have the same size.
  Eigen::VectorXd Filter(const Eigen::VectorXd& x, double dt_s);
  void Reset() { initialised_ = false; }
  const OneEuroOptions& options() const { return options_; }

 private:
  OneEuroOptions options_;
  bool initialised_ = false;
  Eigen::VectorXd x_, dx_;
};

enum class PoseFilterGroup : int { kRootPosition, kTorso, kHead, kArms, kHands, kLegs, kFeet };
inline constexpr int kNumPoseFilterGroups = 7;
// "root_position", "torso", "head", "arms", "hands", "legs", "feet" (the
// config keys).
const char* PoseFilterGroupName(PoseFilterGroup g);

// The group of a joint's rotations, by the default skeleton's names
// (pelvis, spine, chest: torso; neck, head: head; clavicle, shoulder, elbow:
// arms; wrist: hands; hip, knee: legs; ankle, toe: feet); a joint of another
// name takes its nearest named ancestor's group, else torso.
PoseFilterGroup RotationGroupOfJoint(const Skeleton& skeleton, int joint);

// The noise model of one group's DOFs; units are rad (m for root_position).
struct KalmanGroupOptions {
  // > 0: std of the motion's acceleration, units/s^2 (larger follows
  // faster motion, smooths less).
  double accel_sigma = 10;
  // > 0: std of the tracker's error on one frame, units.
  double measurement_sigma = 0.02;
  bool Check() const;
};

struct PoseFilterOptions {
  // Indexed by PoseFilterGroup. Defaults measured on stage_lights, harsh and
  // the Pose2Sim footage (docs/service.md, "Output smoothing").
  std::array<KalmanGroupOptions, kNumPoseFilterGroups> groups = DefaultGroups();
  // 0: filter only, each pose given out at once; 1: one frame of
  // look-ahead (the default): a pose is given out with the next one.
  int lag_frames = 1;
  // A gap between two samples longer than this restarts the filter (s, > 0).
  double max_gap_s = 0.5;

  KalmanGroupOptions& group(PoseFilterGroup g) { return groups[static_cast<int>(g)]; }
  const KalmanGroupOptions& group(PoseFilterGroup g) const { return groups[static_cast<int>(g)]; }
  static std::array<KalmanGroupOptions, kNumPoseFilterGroups> DefaultGroups();
  bool Check() const;
};

// Reads the groups present in `map` (each {accel_sigma, measurement_sigma};
// missing keys keep their value), lag_frames and max_gap_s into *options;
// does not Finish() the map. Throws ConfigError naming the key.
void ReadPoseFilterOptions(YamlMap& map, PoseFilterOptions* options);
// The YAML of the same layout (what ReadPoseFilterOptions reads).
std::string PoseFilterOptionsYaml(const PoseFilterOptions& options);

class PoseFilter {
 public:
  // The skeleton is copied (its DOF layout and joint names are used).
  PoseFilter(const Skeleton& skeleton, const PoseFilterOptions& options = {});

  // Adds the tracker's pose (skeleton.num_dofs()) captured at timestamp_ns.
  // Returns the pose to give out now, if any: with lag_frames 0 this one,
  // filtered; with 1 the previous one, smoothed by this (nothing for the
  // first). A timestamp not after the previous one, or more than max_gap_s
  // after it, restarts the filter: the previous pose comes out as it was
  // filtered, this one starts afresh.
  std::optional<Eigen::VectorXd> Push(const Eigen::VectorXd& dofs, TimestampNs timestamp_ns);
  // The pose still held back (lag_frames 1), filtered, and a restart: at
  // the end of a sequence, or when the track restarts or goes idle.
  std::optional<Eigen::VectorXd> Flush();
  bool pending() const { return pending_; }
  int lag_frames() const { return options_.lag_frames; }

 private:
  // Per DOF: state (value, velocity) and covariance, now and one step back.
  struct DofState {
    Eigen::Vector2d x = Eigen::Vector2d::Zero();
    Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  };
  Skeleton skeleton_;
  PoseFilterOptions options_;
  std::vector<KalmanGroupOptions> dof_noise_;  // per DOF
  std::vector<DofState> now_, prev_;           // filtered at the last / previous push
  std::vector<DofState> predicted_;            // the last push's prediction from prev_
  std::optional<TimestampNs> last_ns_;
  bool pending_ = false;  // lag 1: the last push is not given out yet
  bool have_prev_ = false;
};

}  // namespace stagecap
