#pragma once
// Which 2D detections other views confirm (issue 23: the label term must
// not pull a limb away from detections that agree across views).
//
// Per canonical joint, the frame's robust triangulation (triangulate.h) is
// reprojected into every view that detected the joint:
// - within inlier_px of the detection, and the joint triangulated from at
//   least confirm_min_inliers views whose mean reprojection error is at most
//   confirm_max_error_px: confirmed; its detection gets the wider Geman-McClure
//   scale confirmed_tau_px (ViewDetections::tau_px), so it keeps pulling a
//   limb the fit has lost instead of being written off as an outlier;
// - farther, while at least drop_min_inliers views agree on the joint: the
//   detection contradicts a multi-view consensus (an outlier, a swapped
//   joint) and is dropped (confidence 0).
// Detections of joints that no two views agree on stay as they are.

#include <array>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "tracking/energy.h"
#include "tracking/triangulate.h"

namespace stagecap {

struct DetectionConsensusOptions {
  bool enabled = true;
  // > 0, px: at 8 px (the tracker's tau) a detection 25 cm off at 3.6 m
  // (about 37 px) costs 96 % of an outlier and pulls with 4 % of its
  // strength near the model; at 40 it still pulls with 53 %.
  double confirmed_tau_px = 40.0;
  // >= 2: views that must agree on a joint before one that disagrees is
  // dropped (with 2, either of a disagreeing pair could be the wrong one).
  int drop_min_inliers = 3;
  // >= 2: views that must agree on a joint before their detections are
  // confirmed. Two views agree on any pair of points on corresponding
  // epipolar lines, so two check less than three.
  int confirm_min_inliers = 2;
  // > 0, px: and only when the agreeing views' mean reprojection error is
  // at most this (a tight consensus; a detector whose views agree only
  // within 10-15 px, as BlazePose's do, keeps the ordinary kernel).
  double confirm_max_error_px = 1e9;
  bool Check() const;
};

struct DetectionConsensusStats {
  int confirmed = 0;  // view-joint detections given the wider scale
  int dropped = 0;    // view-joint detections dropped
};

// `triangulated`: TriangulateFrame(cameras, *views, triangulation) (same
// views); `inlier_px` is that triangulation's RobustTriangulationOptions::
// inlier_px. `views[c]` belongs to `cameras[c]`; modified in place.
DetectionConsensusStats ApplyDetectionConsensus(
    const std::vector<Camera>& cameras,
    const std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints>& triangulated,
    double inlier_px, const DetectionConsensusOptions& options, std::vector<ViewDetections>* views);

}  // namespace stagecap
