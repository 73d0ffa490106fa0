#include "core/camera.h"

#include <cmath>

#include "core/check.h"

namespace stagecap {

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

void Camera::SetK(const Eigen::Matrix3d& k) {
  STAGECAP_CHECK(k(0, 1) == 0 && k(1, 0) == 0 && k(2, 0) == 0 && k(2, 1) == 0 && k(2, 2) == 1);
  fx = k(0, 0);
  fy = k(1, 1);
  cx = k(0, 2);
  cy = k(1, 2);
}

bool Camera::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

Eigen::Vector3d Camera::CenterWorld() const { return cam_from_world.Inverse().translation; }

Eigen::Matrix<double, 3, 4> Camera::ProjectionMatrix() const {
  return K() * cam_from_world.ToMatrix();
}

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& p, Eigen::Matrix2d* J) const {
  const double x = p.x(), y = p.y();
  if (model == CameraModel::kOpenCv) {
    const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
                 k3 = distortion[4];
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    if (J != nullptr) {
      const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
      (*J)(0, 0) = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
      (*J)(0, 1) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
      (*J)(1, 0) = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
      (*J)(1, 1) = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
    }
    return {xd, yd};
  }
  // Equidistant fisheye.
  const double k1 = distortion[0], k2 = distortion[1], k3 = distortion[2], k4 = distortion[3];
  const double r = std::sqrt(x * x + y * y);
  if (r < 1e-12) {
    if (J != nullptr) J->setIdentity();
    return p;
  }
  const double theta = std::atan(r);
  const double t2 = theta * theta;
  const double poly = 1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)));
  const double theta_d = theta * poly;
  const double scale = theta_d / r;
  if (J != nullptr) {
    const double dthetad_dtheta =
        1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)));
    const double dtheta_dr = 1.0 / (1.0 + r * r);
    const double dscale_dr = (dthetad_dtheta * dtheta_dr * r - theta_d) / (r * r);
    // d(scale * p)/dp = scale I + p (dscale/dr) (p / r)^T
    const Eigen::Vector2d n = p / r;
    *J = scale * Eigen::Matrix2d::Identity() + dscale_dr * p * n.transpose();
  }
  return scale * p;
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& pd) const {
  if (!HasDistortion()) return pd;
  if (model == CameraModel::kFisheye) {
    // Solve theta_d(theta) = |pd| for theta by Newton, then rescale.
    const double k1 = distortion[0], k2 = distortion[1], k3 = distortion[2], k4 = distortion[3];
    const double rd = pd.norm();
    if (rd < 1e-12) return pd;
    double theta = rd;
    for (int i = 0; i < 30; ++i) {
      const double t2 = theta * theta;
      const double f = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - rd;
      const double df = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)));
      if (df == 0.0) break;
      const double step = f / df;
      theta -= step;
      if (std::abs(step) < 1e-15) break;
    }
    return pd * (std::tan(theta) / rd);
  }
  // Newton on Distort(p) - pd = 0, started at pd.
  Eigen::Vector2d p = pd;
  Eigen::Matrix2d J;
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector2d residual = Distort(p, &J) - pd;
    if (residual.squaredNorm() < 1e-30) break;
    const double det = J.determinant();
    if (std::abs(det) < 1e-12) break;  // left the monotonic range
    p -= J.inverse() * residual;
  }
  return p;
}

Eigen::Vector2d Camera::ImageFromNormalized(const Eigen::Vector2d& p_norm) const {
  const Eigen::Vector2d d = Distort(p_norm);
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector2d Camera::NormalizedFromImage(const Eigen::Vector2d& uv) const {
  return Undistort({(uv.x() - cx) / fx, (uv.y() - cy) / fy});
}

Eigen::Vector2d Camera::ImageFromCam(const Eigen::Vector3d& p_cam,
                                     Eigen::Matrix<double, 2, 3>* J) const {
  const double inv_z = 1.0 / p_cam.z();
  const Eigen::Vector2d p_norm(p_cam.x() * inv_z, p_cam.y() * inv_z);
  if (J == nullptr) return ImageFromNormalized(p_norm);
  Eigen::Matrix2d J_dist;
  const Eigen::Vector2d d = Distort(p_norm, &J_dist);
  Eigen::Matrix<double, 2, 3> J_norm;
  J_norm << inv_z, 0, -p_norm.x() * inv_z, 0, inv_z, -p_norm.y() * inv_z;
  Eigen::Matrix2d F;
  F << fx, 0, 0, fy;
  *J = F * J_dist * J_norm;
  return {fx * d.x() + cx, fy * d.y() + cy};
}

std::optional<Eigen::Vector2d> Camera::Project(const Eigen::Vector3d& p_world) const {
  const Eigen::Vector3d p_cam = cam_from_world * p_world;
  if (p_cam.z() <= kMinDepthM) return std::nullopt;
  return ImageFromCam(p_cam);
}

bool Camera::ProjectWithJacobian(const Eigen::Vector3d& p_world, Eigen::Vector2d* uv,
                                 Eigen::Matrix<double, 2, 3>* J_uv_wrt_p_world) const {
  const Eigen::Vector3d p_cam = cam_from_world * p_world;
  if (p_cam.z() <= kMinDepthM) return false;
  if (!J_uv_wrt_p_world) {
    *uv = ImageFromCam(p_cam);
    return true;
  }
  Eigen::Matrix<double, 2, 3> J_cam;
  *uv = ImageFromCam(p_cam, &J_cam);
  *J_uv_wrt_p_world = J_cam * cam_from_world.RotationMatrix();
  return true;
}

Ray3d Camera::CastRay(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d p_norm = NormalizedFromImage(uv);
  const Eigen::Quaterniond world_from_cam = cam_from_world.rotation.conjugate();
  return {CenterWorld(),
          (world_from_cam * Eigen::Vector3d(p_norm.x(), p_norm.y(), 1.0)).normalized()};
}

}  // namespace stagecap
