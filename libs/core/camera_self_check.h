#pragma once
// A quick self-check of the camera model on a generated camera ring, run by
// `stagecap demo` on a fresh install: projection <-> ray casting consistency,
// analytic Jacobian vs central differences, DLT triangulation of projected
// points, and a calibration.toml text round trip. No files, no cameras.

#include <cstdint>
#include <vector>

#include "core/camera_ring.h"

namespace stagecap {

struct CameraSelfCheckOptions {
  CameraRingOptions ring;             // the default 4-camera 640x480 ring
  int num_points = 2000;              // random points in the capture volume, > 0
  double volume_half_extent_m = 0.8;  // cube around ring.look_at_world, > 0
  std::uint64_t seed = 7;
  // Pass thresholds.
  double max_ray_error_m = 1e-9;
  double max_jacobian_rel_error = 1e-6;
  double max_triangulation_error_m = 1e-7;

  CameraSelfCheckOptions();
  bool Check() const;
};

struct CameraSelfCheckReport {
  struct PerCamera {
    std::string name;
    double visible_fraction = 0;  // points projecting inside the image
    double max_ray_error_m = 0;   // distance of the point to the ray cast through its pixel
    double max_jacobian_rel_error = 0;
  };
  std::vector<PerCamera> cameras;
  double max_triangulation_error_m = 0;
  bool toml_round_trip_ok = false;
  bool passed = false;
};

CameraSelfCheckReport RunCameraSelfCheck(const CameraSelfCheckOptions& options);

}  // namespace stagecap
