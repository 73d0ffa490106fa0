#pragma once
// Camera: a calibrated camera, the OpenCV camera model.
//
// Frames: world (z up, metres), camera (OpenCV: x right, y down, z forward,
// metres), normalized image plane (x/z, y/z), image (pixels, origin at the
// centre of the top-left pixel, u right, v down, as in OpenCV).
//
// Models:
//  - kOpenCv: pinhole with OpenCV's radial-tangential distortion
//      r2 = x^2 + y^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//      xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//      yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//    distortion = [k1, k2, p1, p2, k3] (cv::projectPoints' first five).
//  - kFisheye: OpenCV's equidistant fisheye (cv::fisheye)
//      theta = atan(r), theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8),
//      (xd, yd) = (theta_d / r) (x, y); distortion = [k1, k2, k3, k4, 0].
// Then u = fx xd + cx, v = fy yd + cy (no skew).
//
// All projection functions are pure and thread-safe. Points at or behind the
// camera (z <= kMinDepthM) do not project.

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "core/rigid3.h"

namespace stagecap {

enum class CameraModel { kOpenCv, kFisheye };

// A ray in world coordinates: p(s) = origin_world + s * direction_world, s >= 0,
// |direction_world| = 1.
struct Ray3d {
  Eigen::Vector3d origin_world;
  Eigen::Vector3d direction_world;
};

class Camera {
 public:
  static constexpr double kMinDepthM = 1e-6;

  std::string name;
  int width = 0;                          // pixels
  int height = 0;                         // pixels
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  CameraModel model = CameraModel::kOpenCv;
  // kOpenCv: [k1, k2, p1, p2, k3]; kFisheye: [k1, k2, k3, k4, unused = 0].
  std::array<double, 5> distortion{};
  Rigid3d cam_from_world;

  Eigen::Matrix3d K() const;
  void SetK(const Eigen::Matrix3d& k);  // requires zero skew and a last row [0 0 1]
  bool HasDistortion() const;

  // Camera centre in world coordinates, metres.
  Eigen::Vector3d CenterWorld() const;
  // Undistorted projection matrix K [R | t] (3x4), for DLT triangulation of
  // undistorted pixels.
  Eigen::Matrix<double, 3, 4> ProjectionMatrix() const;

  // Normalized plane -> distorted normalized plane; optional 2x2 Jacobian
  // d(distorted)/d(normalized).
  Eigen::Vector2d Distort(const Eigen::Vector2d& p_norm,
                          Eigen::Matrix2d* J_distorted_wrt_norm = nullptr) const;
  // Inverse of Distort by Newton iterations (converges to < 1e-14 inside the
  // model's monotonic range; returns the best iterate otherwise).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& p_distorted) const;

  // Image pixel <-> normalized (undistorted) plane.
  Eigen::Vector2d ImageFromNormalized(const Eigen::Vector2d& p_norm) const;
  Eigen::Vector2d NormalizedFromImage(const Eigen::Vector2d& uv) const;

  // Camera-frame point -> pixel. Precondition: p_cam.z() > kMinDepthM (checked
  // by the callers below; this one is the unchecked hot path). Optional 2x3
  // Jacobian d(uv)/d(p_cam).
  Eigen::Vector2d ImageFromCam(const Eigen::Vector3d& p_cam,
                               Eigen::Matrix<double, 2, 3>* J_uv_wrt_p_cam = nullptr) const;

  // World point -> pixel; nullopt when the point is not in front of the camera.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_world) const;
  // Same with the 2x3 Jacobian d(uv)/d(p_world) (may be null); returns false
  // (and leaves the outputs untouched) when the point is not in front of the
  // camera.
  bool ProjectWithJacobian(const Eigen::Vector3d& p_world, Eigen::Vector2d* uv,
                           Eigen::Matrix<double, 2, 3>* J_uv_wrt_p_world) const;

  // The ray through pixel `uv` (distorted image coordinates) in world frame.
  Ray3d CastRay(const Eigen::Vector2d& uv) const;

  bool IsInImage(const Eigen::Vector2d& uv) const {
    return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() < width - 0.5 && uv.y() < height - 0.5;
  }
};

}  // namespace stagecap
