#pragma once
// Rigid3d: a rigid transform y = R x + t between two named frames.
//
// Name variables after the frames they map between, as in COLMAP:
// `cam_from_world` maps a world point into the camera frame,
// `p_cam = cam_from_world * p_world`. Composition reads right to left:
// `cam_from_body = cam_from_world * world_from_body`. Units: metres.
// The rotation is stored as a unit quaternion.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace stagecap {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : rotation(rotation.normalized()), translation(translation) {}
  Rigid3d(const Eigen::Matrix3d& rotation_matrix, const Eigen::Vector3d& translation)
      : rotation(Eigen::Quaterniond(rotation_matrix).normalized()), translation(translation) {}

  // From a Rodrigues (axis * angle, radians) vector and a translation, the
  // convention of OpenCV's rvec/tvec and of calibration.toml.
  static Rigid3d FromRodrigues(const Eigen::Vector3d& rvec, const Eigen::Vector3d& tvec);
  // Rotation as a Rodrigues vector, angle in [0, pi].
  Eigen::Vector3d RotationRodrigues() const;

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }
  // [R | t], 3x4.
  Eigen::Matrix<double, 3, 4> ToMatrix() const;

  Rigid3d Inverse() const {
    const Eigen::Quaterniond inv = rotation.conjugate();
    return Rigid3d(inv, -(inv * translation));
  }

  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  Rigid3d operator*(const Rigid3d& other) const {
    return Rigid3d(rotation * other.rotation, rotation * other.translation + translation);
  }
};

// Rotation matrix from a Rodrigues vector; exact identity for |rvec| == 0.
Eigen::Matrix3d RotationFromRodrigues(const Eigen::Vector3d& rvec);

}  // namespace stagecap
