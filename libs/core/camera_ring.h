#pragma once
// Camera rings: the studio layouts the project generates itself (self-check,
// simulator defaults). Cameras stand on a horizontal circle around the capture
// volume and look at a common point. World frame: z up, metres.

#include <vector>

#include <Eigen/Core>

#include "core/camera.h"

namespace stagecap {

struct CameraRingOptions {
  int num_cameras = 4;                       // >= 1
  double radius_m = 3.5;                     // > 0, horizontal distance to look_at's axis
  double height_m = 1.6;                     // camera centre height above the floor
  Eigen::Vector3d look_at_world{0, 0, 1.0};  // the point every camera looks at
  double start_angle_deg = 0.0;              // azimuth of camera 1 (0 = on +x)
  int width = 640;                           // pixels, > 0
  int height = 480;                          // pixels, > 0
  double horizontal_fov_deg = 60.0;          // in (0, 180)
  // OpenCV distortion [k1, k2, p1, p2, k3], the same for every camera.
  std::array<double, 5> distortion{};
  std::string name_prefix = "cam_";  // names cam_01, cam_02, ...

  bool Check() const;
};

// Cameras evenly spaced in azimuth. Throws OptionsError on invalid options.
std::vector<Camera> MakeCameraRing(const CameraRingOptions& options);

// cam_from_world of a camera at `center_world` looking at `target_world`
// with the image's up direction as close to world +z as possible (OpenCV
// camera axes: x right, y down, z forward). Requires target != center and a
// viewing direction that is not vertical.
Rigid3d LookAt(const Eigen::Vector3d& center_world, const Eigen::Vector3d& target_world,
               const Eigen::Vector3d& up_world = Eigen::Vector3d::UnitZ());

}  // namespace stagecap
