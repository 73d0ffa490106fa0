#pragma once
// Linear (DLT) triangulation of one point from several calibrated views.
//
// Input pixels are distorted image coordinates (what a detector reports);
// they are undistorted with each camera's model before the DLT. Each view may
// carry a weight (e.g. detection confidence); rows are scaled by it. The
// result minimises the algebraic error; robust variants (RANSAC over views)
// are built on it by the tracking layer.

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"

namespace stagecap {

struct PointObservation {
  const Camera* camera = nullptr;  // not owned
  Eigen::Vector2d uv;              // pixels, distorted
  double weight = 1.0;             // >= 0
};

// Returns nullopt with fewer than two usable (weight > 0) views or when the
// point ends up behind any weighted camera.
std::optional<Eigen::Vector3d> TriangulateDlt(const std::vector<PointObservation>& observations);

}  // namespace stagecap
