#pragma once
// Extrinsic calibration of several cameras in one world frame (z up, metres).
// Intrinsics (K, distortion, size) come in with the cameras and stay fixed;
// every method sets cam_from_world of each camera.
//
// (a) Board seen by several cameras at once (ExtrinsicsFromBoard): per view
//     cam_from_board by PnP; pairwise relative poses (the median over shared
//     frames) chained along a maximum spanning tree of shared views from the
//     reference camera; then a joint bundle adjustment of all cameras and all
//     board poses (bundle_adjustment.h). World frame = the board in the
//     reference frame (the "floor board"): origin at its first inner corner,
//     x along its rows, z up (flipped to point towards the cameras).
// (b) Known scene points (ExtrinsicsFromPoints): per camera PnP (RANSAC with
//     >= 6 points, else iterative from >= 4) and LM refinement; the world is
//     the points' frame.
// (c) A person moving through the volume (ExtrinsicsFromPerson): 2D joint
//     detections of synchronised views are correspondences (frame, joint);
//     relative poses from the essential matrix (RANSAC) of the best pair,
//     incremental registration of the other cameras by PnP against the
//     triangulated joints, bundle adjustment over cameras and 3D joints with
//     outlier removal; then the world frame: up from the body (feet -> head)
//     refined by a plane through the stance feet, floor at the lowest foot
//     joints, origin below the mean body position, x towards the first
//     camera; metric scale from the known height of the top joint, or a
//     known distance between two cameras.
//
// Too little data (fewer views, shared frames or points than needed) throws
// CalibrationError with the counts, never a degenerate calibration.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calibration/board.h"
#include "calibration/bundle_adjustment.h"
#include "core/calibration_io.h"  // CalibrationError
#include "core/camera.h"

namespace stagecap {

// ---------------------------------------------------------------- (a) board
struct BoardExtrinsicsOptions {
  int reference_frame = -1;    // frame whose board defines the world; -1 = seen by most cameras
  int min_corners = 6;         // per view
  int min_shared_frames = 1;   // frames two cameras must share to be linked
  bool board_is_floor = true;  // z up = away from the board towards the cameras
  BundleAdjustmentOptions ba;
  bool Check() const;
};

struct BoardExtrinsicsResult {
  std::vector<Camera> cameras;
  std::vector<std::optional<Rigid3d>> world_from_board;  // per frame
  BundleAdjustmentSummary ba;
  int reference_frame = -1;
  std::vector<double> rms_px_per_camera;
};

// detections[c][f]: the board in camera c at frame f (found = false when not
// seen). All cameras must have the same number of frames.
BoardExtrinsicsResult ExtrinsicsFromBoard(
    const std::vector<Camera>& cameras, const std::vector<std::vector<BoardDetection>>& detections,
    const BoardOptions& board, const BoardExtrinsicsOptions& options);

// --------------------------------------------------------------- (b) points
struct ScenePoints {
  std::map<std::string, Eigen::Vector3d> world;  // name -> p_world, metres
  // camera name -> point name -> pixel (distorted)
  std::map<std::string, std::map<std::string, Eigen::Vector2d>> observations;
};

// Text file, one record a line ('#' comments):
//   point NAME X Y Z          world coordinates, metres
//   obs CAMERA NAME U V       pixel of point NAME in camera CAMERA
// Throws CalibrationError naming the file and line.
ScenePoints ReadScenePoints(const std::filesystem::path& path);

struct PointsExtrinsicsResult {
  std::vector<Camera> cameras;
  std::vector<double> rms_px_per_camera;
  std::vector<int> points_per_camera;
};
PointsExtrinsicsResult ExtrinsicsFromPoints(const std::vector<Camera>& cameras,
                                            const ScenePoints& points);

// --------------------------------------------------------------- (c) person
struct JointDetection2d {
  int frame = 0;
  int joint = 0;                                 // index into joint_names
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // pixels, distorted
  double confidence = 1.0;
};

struct PersonDetections {
  std::vector<std::string> joint_names;
  std::vector<std::vector<JointDetection2d>> per_camera;  // parallel to the cameras
};

struct PersonExtrinsicsOptions {
  double min_confidence = 0.3;  // detections below are ignored
  double ransac_px = 4.0;       // essential matrix / PnP inlier threshold, pixels
  double outlier_px = 8.0;      // observations above after BA are dropped (then BA again)
  int min_pair_points = 30;     // correspondences a camera pair needs
  // Metric scale: the highest joint's height above the lowest foot joint when
  // the person stands upright (95th percentile over frames), metres; 0 = not used.
  double top_joint_height_m = 0;
  // Or a known distance between two cameras' centres: {index a, index b, metres}.
  int baseline_camera_a = -1, baseline_camera_b = -1;
  double baseline_m = 0;
  BundleAdjustmentOptions ba;
  bool Check() const;
};

struct PersonExtrinsicsResult {
  std::vector<Camera> cameras;
  std::vector<Eigen::Vector3d> points_world;    // the triangulated joints used
  std::vector<std::pair<int, int>> point_keys;  // (frame, joint) per point
  BundleAdjustmentSummary ba;
  std::vector<double> rms_px_per_camera;
  std::vector<int> observations_per_camera;
  std::string scale_source;      // "top joint height", "baseline", "none (arbitrary units)"
  std::vector<std::string> log;  // steps, for the command's output
};

PersonExtrinsicsResult ExtrinsicsFromPerson(const std::vector<Camera>& cameras,
                                            const PersonDetections& detections,
                                            const PersonExtrinsicsOptions& options);

}  // namespace stagecap
