#pragma once
// Fitting the skeleton to 3D joint positions (inverse kinematics): the start
// of tracking from triangulated detections, and the bridge from pose files
// that carry joint positions (SPEC.md pose JSONL, Pose2Sim .trc) to DOFs.
//
//   minimise  sum_j w_j |p_j(theta) - t_j|^2  +  prior_weight |theta - theta_0|^2
//   subject to the joint limits of the skeleton
//
// over the skeleton's DOFs theta (radians, metres), t_j the targets of the
// canonical joints (world frame, metres, weight 0 = absent), theta_0 the
// initial pose. Levenberg-Marquardt on the analytic point Jacobians of
// body/skeleton.h; every step is projected onto the limit box.
//
// Bone lengths: FitBoneLengthsToTargets scales the skeleton's rest offsets so
// that the distances between canonical joints match the median distances in
// a set of frames (left and right averaged: the body is close to symmetric,
// triangulation noise is not).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "body/skeleton.h"
#include "core/joints.h"
#include "io/pose_jsonl.h"

namespace stagecap {

struct PointTarget {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();  // metres
  double weight = 0;                                  // >= 0; 0 = absent
};
using CanonicalTargets = std::array<PointTarget, kNumCanonicalJoints>;

struct SkeletonFitOptions {
  int max_iterations = 200;    // LM iterations, > 0
  double prior_weight = 1e-4;  // toward the initial pose, per DOF, >= 0
  double initial_damping = 1e-2;
  // FitSkeletonFromScratch: restarts of the worst joint's chain while the
  // RMS error is above the threshold.
  int restarts = 24;
  double restart_above_m = 0.005;
  double tolerance = 1e-9;  // stop when the cost decreases by less (relative)
  bool Check() const;
};

struct SkeletonFitResult {
  Eigen::VectorXd dofs;
  double rms_m = 0;  // weighted RMS distance of the targeted joints
  int iterations = 0;
  int targets = 0;  // joints with weight > 0
};

// A starting pose: the root translated so the hips (or the pelvis) match,
// its yaw from the hip and shoulder lines; everything else at rest. Throws
// std::invalid_argument when neither the pelvis nor both hips are targeted.
Eigen::VectorXd InitialPoseFromTargets(const Skeleton& skeleton, const CanonicalTargets& targets);

SkeletonFitResult FitSkeletonToTargets(const Skeleton& skeleton, const CanonicalTargets& targets,
                                       const Eigen::VectorXd& initial,
                                       const SkeletonFitOptions& options = {});

// InitialPoseFromTargets followed by a fit from there and from the pose
// turned by 180 degrees (the hip line alone cannot tell front from back when
// the shoulders are missing), the better one; then, while the error stays
// above options.restart_above_m, random restarts of the worst joint's chain.
SkeletonFitResult FitSkeletonFromScratch(const Skeleton& skeleton, const CanonicalTargets& targets,
                                         const SkeletonFitOptions& options = {});

// Targets from a pose file frame (io/pose_jsonl.h): every canonical joint
// name present gets weight 1; other names are ignored.
CanonicalTargets TargetsFromPoseFrame(const PoseFrame& pose);

// DOFs for frames 0..num_frames-1 of a pose file: the first frame with
// targets from scratch, later ones warm-started from the previous result
// (from scratch again when the warm start ends above restart_above_m x 4).
// Frames the file lacks, or with too few targets, repeat the previous pose.
// Throws std::invalid_argument when no frame can be fitted.
std::vector<Eigen::VectorXd> FitSkeletonToPoseSequence(const Skeleton& skeleton,
                                                       const std::vector<PoseFrame>& poses,
                                                       std::int64_t num_frames,
                                                       const SkeletonFitOptions& options = {},
                                                       double* median_rms_m = nullptr);

struct BoneLengthReport {
  // Per measured segment: name ("l_shoulder-l_elbow"), rest and fitted
  // length (metres), frames it was measured in.
  struct Segment {
    std::string name;
    double rest_m = 0, fitted_m = 0;
    int frames = 0;
  };
  std::vector<Segment> segments;
};

// Returns a copy of `skeleton` whose bone lengths follow the targets (median
// over frames where both ends have weight > 0; segments seen in fewer than
// `min_frames` frames keep the rest length scaled by the overall ratio).
Skeleton FitBoneLengthsToTargets(const Skeleton& skeleton,
                                 const std::vector<CanonicalTargets>& frames, int min_frames = 3,
                                 BoneLengthReport* report = nullptr);

}  // namespace stagecap
