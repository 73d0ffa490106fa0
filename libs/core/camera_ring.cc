#include "core/camera_ring.h"

#include <cmath>

#include <fmt/format.h>

#include "core/check.h"
#include "core/options.h"

namespace stagecap {

bool CameraRingOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(num_cameras, 1);
  STAGECAP_CHECK_OPTION_GT(radius_m, 0.0);
  STAGECAP_CHECK_OPTION_GT(width, 0);
  STAGECAP_CHECK_OPTION_GT(height, 0);
  STAGECAP_CHECK_OPTION_GT(horizontal_fov_deg, 0.0);
  STAGECAP_CHECK_OPTION_LT(horizontal_fov_deg, 180.0);
  STAGECAP_CHECK_OPTION(std::abs(height_m - look_at_world.z()) < 10.0 * radius_m);
  return true;
}

Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = target - center;
  STAGECAP_CHECK(z.norm() > 1e-9);
  const Eigen::Vector3d z_cam = z.normalized();
  const Eigen::Vector3d x_raw = z_cam.cross(up);
  STAGECAP_CHECK_MSG(x_raw.norm() > 1e-9, "viewing direction is parallel to up");
  const Eigen::Vector3d x_cam = x_raw.normalized();
  const Eigen::Vector3d y_cam = z_cam.cross(x_cam);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x_cam, y_cam, z_cam;
  const Eigen::Matrix3d cam_from_world = world_from_cam.transpose();
  return Rigid3d(cam_from_world, -(cam_from_world * center));
}

std::vector<Camera> MakeCameraRing(const CameraRingOptions& o) {
  ThrowIfInvalid(o, "CameraRingOptions");
  const double f = 0.5 * o.width / std::tan(0.5 * o.horizontal_fov_deg * M_PI / 180.0);
  std::vector<Camera> cameras;
  for (int i = 0; i < o.num_cameras; ++i) {
    const double azimuth = (o.start_angle_deg + 360.0 * i / o.num_cameras) * M_PI / 180.0;
    const Eigen::Vector3d center(o.look_at_world.x() + o.radius_m * std::cos(azimuth),
                                 o.look_at_world.y() + o.radius_m * std::sin(azimuth), o.height_m);
    Camera c;
    c.name = fmt::format("{}{:02d}", o.name_prefix, i + 1);
    c.width = o.width;
    c.height = o.height;
    c.fx = c.fy = f;
    c.cx = 0.5 * (o.width - 1);
    c.cy = 0.5 * (o.height - 1);
    c.distortion = o.distortion;
    c.cam_from_world = LookAt(center, o.look_at_world);
    cameras.push_back(c);
  }
  return cameras;
}

}  // namespace stagecap
