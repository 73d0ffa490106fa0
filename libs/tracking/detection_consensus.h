#pragma once
// Which 2D detections other views confirm (issue 23: the label term must
// not pull a limb away from detections that agree across views).
//
// Per canonical joint, the frame's robust triangulation (triangulate.h) is
// reprojected into every view that detected the joint:
// - within inlier_px of the detection, an upper-body joint (or any, with
//   confirm_legs), triangulated from at least confirm_min_inliers views
//   whose mean reprojection error is at most confirm_max_error_px:
//   confirmed; its detection gets the wider Geman-McClure scale
//   confirmed_tau_px (ViewDetections::tau_px), so it keeps pulling a limb the
//   fit has lost instead of being written off as an outlier;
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
  // > 0, px. At the tracker's 8 px a detection 25 cm off at 3.6 m (37 px)
  // pulls with 0.2 % of its strength near the model, at 20 px with 11 %,
  // at 40 px with 54 %. A wide one also pulls a real detector's 10-20 px
  // errors (consistent across views) against the labels: with BlazePose,
  // full over 5 scenes summed 19.5 cm at 40 px, 18.8 without the consensus;
  // 20 px is as good as none there and keeps most of the gain on simulated
  // detections (docs/tracking.md, "Robust limbs").
  double confirmed_tau_px = 20.0;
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
  // Confirm the legs' detections (hips to toes) too. Off: BlazePose's ankle
  // points sit off our ankles by more than the fitted offsets take up, and
  // the wider kernel pulls the feet there against the shoe and trouser
  // labels (full, ankles: harsh 3.9 / 3.7 cm without the consensus, 4.4 /
  // 4.1 with the legs confirmed, 3.9 / 3.7 without; docs/tracking.md).
  bool confirm_legs = false;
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
