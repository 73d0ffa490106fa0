#pragma once
// Calibration report: reprojection errors of multi-view observations and a
// picture of the camera layout.
//
// Observations are 2D points (distorted pixels) keyed by a point id shared by
// the views (e.g. frame * joints + joint of a person, frame * corners + id of
// a board). Each point seen by >= 2 cameras is triangulated (DLT, dropping
// the worst view while any view is off by more than `inlier_px`) and
// reprojected into every camera that saw it; per camera the RMS, median and
// 90th percentile of the error (px) are reported, inliers and outliers alike
// (outliers counted separately).
//
// The layout PNG: top view (x-y) and side view (x-z) of the world with the
// cameras (centre, optical axis, name), the floor origin and the triangulated
// points, and per camera a thumbnail of its image frame with the observed
// points (green) and the reprojection errors magnified (red).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace stagecap {

struct KeyedObservation {
  std::int64_t point = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
};

struct ReprojectionReportOptions {
  double inlier_px = 20.0;  // > 0
  bool Check() const;
};

struct CameraReprojectionStats {
  std::string name;
  int count = 0;                                 // observations of triangulated points
  int outliers = 0;                              // above inlier_px
  double rms_px = 0, median_px = 0, p90_px = 0;  // over the inliers
};

struct CalibrationReport {
  std::vector<CameraReprojectionStats> cameras;
  int points = 0;
  double median_px = 0;  // all cameras, inliers
  std::vector<Eigen::Vector3d> points_world;
  // Per camera: (observed, reprojected) pixel pairs, for the picture.
  std::vector<std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>> residuals;
};

// observations[c]: the observations of camera c (parallel to cameras).
CalibrationReport ComputeReprojectionReport(
    const std::vector<Camera>& cameras,
    const std::vector<std::vector<KeyedObservation>>& observations,
    const ReprojectionReportOptions& options = {});

std::string FormatReprojectionReport(const CalibrationReport& report);

// The layout picture (CV_8UC3). `magnify` scales the error vectors; 0 =
// automatic (the median error drawn ~6 px long, x1 .. x50).
cv::Mat DrawCalibrationLayout(const std::vector<Camera>& cameras, const CalibrationReport& report,
                              double magnify = 0);

}  // namespace stagecap
