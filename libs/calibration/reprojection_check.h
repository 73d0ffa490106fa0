#pragma once
// Independent check of a calibration against real data: 3D points of a
// sequence (e.g. Pose2Sim's triangulated .trc) are projected into every camera
// and compared with 2D keypoints detected in the same frames (e.g. OpenPose).
//
// The 3D points may be in another axis convention than the calibration's
// world frame (Pose2Sim's .trc is Y-up). With `search_axis_alignment` the
// check tries the 24 proper axis permutations/sign flips R (p_world =
// R * p_points) and keeps the one with the lowest median reprojection error;
// the runner-up's median is reported too, so a wrong convention is visible
// (hundreds of px) next to the right one (tens of px at most).

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "io/openpose.h"
#include "io/trc.h"

namespace stagecap {

struct ReprojectionCheckOptions {
  double min_confidence = 0.3;        // keypoints below are ignored, in [0, 1]
  bool search_axis_alignment = true;  // else use world_from_points
  Eigen::Matrix3d world_from_points = Eigen::Matrix3d::Identity();
  bool Check() const;
};

struct ReprojectionStats {
  std::string name;
  int count = 0;
  double median_px = 0, mean_px = 0, p90_px = 0;
};

struct ReprojectionCheckResult {
  Eigen::Matrix3d world_from_points = Eigen::Matrix3d::Identity();
  std::string alignment;  // e.g. "world (x, y, z) = points (z, x, y)"
  double overall_median_px = 0;
  double runner_up_median_px = -1;  // best wrong alignment; -1 without search
  std::vector<ReprojectionStats> per_camera;
  std::vector<ReprojectionStats> per_joint;    // over all cameras
  std::vector<std::string> unmatched_markers;  // markers with no keypoint of that name
};

// `keypoints[c]` are the per-frame keypoints of camera `cameras[c]`; frame i of
// each sequence pairs with row i of `points`. In each frame, the person whose
// keypoints best match the projected points is used (files may hold
// bystanders). Markers are paired with keypoints by name (KeypointNames).
// Throws std::invalid_argument when nothing can be paired.
ReprojectionCheckResult RunReprojectionCheck(const std::vector<Camera>& cameras,
                                             const TrcData& points,
                                             const std::vector<OpenPoseSequence>& keypoints,
                                             KeypointLayout layout,
                                             const ReprojectionCheckOptions& options);

// The 24 rotation matrices whose entries are 0 or +-1.
std::vector<Eigen::Matrix3d> AxisAlignedRotations();
// "world (x, y, z) = points (z, -x, y)".
std::string DescribeAxisAlignment(const Eigen::Matrix3d& world_from_points);

}  // namespace stagecap
