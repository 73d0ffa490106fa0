#pragma once
// Detector joint offsets (energy.h DetectorJointOffsets): where a 2D joint
// detector's points sit relative to stagecap's skeleton joints, as an offset
// in each joint's frame (metres). Fitted on a simulated session, where the
// true pose is known: per canonical joint k, the offset o_k minimising
//   sum over frames f, views v of  c_fvk * huber(|project_v(p_k(f) + R_k(f) o_k) - uv_fvk|)
// (p_k, R_k: the joint's world position and frame in the true pose; uv, c:
// the detector's point and confidence), plus a weak prior |o_k| / prior_sigma_m
// for joints seen rarely. Ceres, numeric derivatives of the camera model.
//
// File (YAML): {detector: "...", source: "...", offsets: {l_hip: [x, y, z], ...}};
// joints not listed are zero. Read strictly (unknown joint names are errors
// naming the file).

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "body/skeleton.h"
#include "core/camera.h"
#include "tracking/energy.h"

namespace stagecap {

struct DetectorOffsetFitOptions {
  double huber_px = 6.0;        // > 0: residuals beyond are outliers (flips, swaps)
  double min_confidence = 0.3;  // detections below are ignored
  double prior_sigma_m = 0.10;  // > 0: weak pull towards zero
  int min_observations = 20;    // fewer: the joint keeps offset zero
  bool Check() const;
};

struct DetectorOffsetReport {
  struct Joint {
    std::string name;
    int observations = 0;
    double median_before_px = 0, median_after_px = 0;  // reprojection error
    Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
  };
  std::vector<Joint> joints;  // canonical order
};

// dofs[f]: the true pose of frame f; detections[v][f]: view v's detections
// of frame f (empty where none).
DetectorJointOffsets FitDetectorOffsets(const Skeleton& skeleton,
                                        const std::vector<Camera>& cameras,
                                        const std::vector<Eigen::VectorXd>& dofs,
                                        const std::vector<std::vector<ViewDetections>>& detections,
                                        const DetectorOffsetFitOptions& options = {},
                                        DetectorOffsetReport* report = nullptr);

// Throw ConfigError / std::runtime_error naming the file.
DetectorJointOffsets LoadDetectorOffsets(const std::filesystem::path& path);
void SaveDetectorOffsets(const std::filesystem::path& path, const DetectorJointOffsets& offsets,
                         const std::string& detector, const std::string& source);

}  // namespace stagecap
