#pragma once
// Bundle adjustment of camera extrinsics (Ceres) and the geometry helpers
// the extrinsic methods share.
//
// Intrinsics are fixed: each observation is undistorted once with its
// camera's model (pinhole or fisheye) to the normalized plane, and the
// residual is f * (projection - observation) on that plane, i.e. pixels to
// first order, for any lens model. Poses are cam_from_world (angle-axis and
// translation, metres); points are p_world. A robust (Huber) loss of scale
// loss_px limits the pull of outliers (swapped or wrong detections).
//
// Gauge: the caller fixes the cameras in `fixed_cameras` (e.g. the first
// camera of a person calibration, whose scale stays free and is set later)
// or, for boards, the reference board pose.

#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/rigid3.h"

namespace stagecap {

struct BundleAdjustmentOptions {
  double loss_px = 2.0;  // Huber scale, pixels; <= 0 = plain least squares
  int max_iterations = 100;
  double function_tolerance = 1e-8;
  int num_threads = 1;
  // Holds the distance between the centres of these two cameras at its
  // initial value (a stiff prior): fixes the scale gauge of a reconstruction
  // without metric input. -1 = off.
  int scale_anchor_a = -1, scale_anchor_b = -1;
  bool Check() const;
};

struct BundleAdjustmentSummary {
  int cameras = 0, points = 0, observations = 0;
  double initial_rms_px = 0, final_rms_px = 0;  // first-order pixels, unweighted
  int iterations = 0;
  double seconds = 0;
  bool converged = false;
};

// An observation of point `point` in camera `camera`, distorted pixels.
struct PointObservation2d {
  int camera = 0;
  int point = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  double weight = 1.0;  // e.g. detection confidence, > 0
};

// Refines cam_from_world of every camera not in `fixed_cameras` and every
// point that is observed. Points without observations are left alone.
BundleAdjustmentSummary BundleAdjustPoints(std::vector<Camera>& cameras,
                                           std::vector<Eigen::Vector3d>& points_world,
                                           const std::vector<PointObservation2d>& observations,
                                           const std::set<int>& fixed_cameras,
                                           const BundleAdjustmentOptions& options);

// An observation of board corner `corner_board` (board frame) of board pose
// `board` in camera `camera`.
struct BoardObservation2d {
  int camera = 0;
  int board = 0;
  Eigen::Vector3d corner_board = Eigen::Vector3d::Zero();
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
};

// Refines cameras (except fixed_cameras) and world_from_board poses (except
// fixed_boards) from board corner observations.
BundleAdjustmentSummary BundleAdjustBoards(std::vector<Camera>& cameras,
                                           std::vector<Rigid3d>& world_from_boards,
                                           const std::vector<BoardObservation2d>& observations,
                                           const std::set<int>& fixed_cameras,
                                           const std::set<int>& fixed_boards,
                                           const BundleAdjustmentOptions& options);

// DLT triangulation from normalized (undistorted) coordinates and
// cam_from_world poses; nullopt when behind a camera or degenerate.
std::optional<Eigen::Vector3d> TriangulateNormalized(const std::vector<Rigid3d>& cam_from_world,
                                                     const std::vector<Eigen::Vector2d>& xn);

// A similarity dst = scale * R * src + t.
struct Similarity3d {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const {
    return scale * (rotation * p) + translation;
  }
};

// Least-squares similarity (Umeyama 1991) taking `src` onto `dst` (>= 3
// non-collinear points, same size).
Similarity3d AlignSimilarity(const std::vector<Eigen::Vector3d>& src,
                             const std::vector<Eigen::Vector3d>& dst);

// Applies world_new = sim * world_old to the cameras (poses only; the scale
// changes translations).
void TransformCameras(const Similarity3d& new_from_old, std::vector<Camera>& cameras);

// Per camera: centre distance and rotation angle between `estimate` and
// `truth` after aligning the estimate's centres onto the truth's with a
// similarity (cameras paired by index).
struct CameraPoseError {
  std::string name;
  double center_error_m = 0;
  double rotation_error_deg = 0;
};
struct CalibrationComparison {
  Similarity3d truth_from_estimate;
  std::vector<CameraPoseError> cameras;
  double max_center_error_m = 0, max_rotation_error_deg = 0;
  // Angle between the estimate's world z and the truth's after the
  // alignment: how well the estimate's "up" matches (both frames are z up).
  double up_error_deg = 0;
};
CalibrationComparison CompareExtrinsics(const std::vector<Camera>& estimate,
                                        const std::vector<Camera>& truth, bool similarity = true);

}  // namespace stagecap
