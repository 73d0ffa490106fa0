#include "core/rigid3.h"

namespace stagecap {

Eigen::Matrix3d RotationFromRodrigues(const Eigen::Vector3d& rvec) {
  const double angle = rvec.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix();
}

Rigid3d Rigid3d::FromRodrigues(const Eigen::Vector3d& rvec, const Eigen::Vector3d& tvec) {
  return Rigid3d(RotationFromRodrigues(rvec), tvec);
}

Eigen::Vector3d Rigid3d::RotationRodrigues() const {
  Eigen::AngleAxisd aa(rotation);
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > M_PI) {  // Eigen may return (2 pi - a) about -axis
    angle = 2.0 * M_PI - angle;
    axis = -axis;
  }
  return axis * angle;
}

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = RotationMatrix();
  m.col(3) = translation;
  return m;
}

}  // namespace stagecap
