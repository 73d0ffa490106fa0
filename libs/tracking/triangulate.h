#pragma once
// Robust triangulation of 2D joint detections from several calibrated views
// (what FreeMoCap / Pose2Sim / Anipose do, and the start of tracking):
// per joint, RANSAC over pairs of views (DLT of the pair, views whose
// reprojection error is below inlier_px are inliers), then a
// confidence-weighted DLT over the best pair's inliers. Pixels are distorted
// image coordinates; points are world frame, metres.
//
// The `triangulate` baseline adds a causal low-pass filter per joint
// (JointFilter: exponential smoothing whose cut-off rises with the speed,
// the "1 euro" filter of Casiez et al. 2012), no body model.

#include <array>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/joints.h"
#include "tracking/energy.h"        // ViewDetections
#include "tracking/pose_filter.h"   // OneEuroFilter
#include "tracking/skeleton_fit.h"  // CanonicalTargets

namespace stagecap {

struct RobustTriangulationOptions {
  double min_confidence = 0.2;  // detections below are ignored, [0, 1]
  double inlier_px = 15.0;      // > 0
  int min_views = 2;            // inliers needed, >= 2
  bool Check() const;
};

struct TriangulatedJoint {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  int inliers = 0;
  double mean_error_px = 0;  // over the inliers
};

// One joint: detections (uv, confidence) per view, parallel to `cameras`.
std::optional<TriangulatedJoint> TriangulateRobust(const std::vector<Camera>& cameras,
                                                   const std::vector<Eigen::Vector2d>& uv,
                                                   const std::vector<double>& confidence,
                                                   const RobustTriangulationOptions& options = {});

// All canonical joints of a frame; `views[c]` belongs to `cameras[c]`.
std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints> TriangulateFrame(
    const std::vector<Camera>& cameras, const std::vector<ViewDetections>& views,
    const RobustTriangulationOptions& options = {});

// Skeleton-fit targets (weight 1) from the joints triangulated with at least
// min_inliers views; *count: how many.
CanonicalTargets TriangulatedTargets(
    const std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints>& joints,
    int min_inliers = 0, int* count = nullptr);

struct JointFilterOptions {
  double min_cutoff_hz = 1.5;  // cut-off at rest, > 0
  double beta = 0.5;           // cut-off increase per m/s, >= 0
  double derivative_cutoff_hz = 1.0;
  bool Check() const;
};

// 1 euro filter (pose_filter.h) of one 3D point; Reset on a gap.
class JointFilter {
 public:
  explicit JointFilter(const JointFilterOptions& options = {});
  Eigen::Vector3d Filter(const Eigen::Vector3d& p, double dt_s) { return filter_.Filter(p, dt_s); }
  void Reset() { filter_.Reset(); }

 private:
  OneEuroFilter filter_;
};

}  // namespace stagecap
