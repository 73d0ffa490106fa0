#include "core/triangulation.h"

#include <Eigen/SVD>

namespace stagecap {

std::optional<Eigen::Vector3d> TriangulateDlt(const std::vector<PointObservation>& observations) {
  Eigen::Matrix<double, Eigen::Dynamic, 4> A(2 * observations.size(), 4);
  int rows = 0;
  for (const PointObservation& obs : observations) {
    if (obs.camera == nullptr || !(obs.weight > 0)) continue;
    const Eigen::Vector2d n = obs.camera->NormalizedFromImage(obs.uv);
    const Eigen::Matrix<double, 3, 4> P = obs.camera->cam_from_world.ToMatrix();
    A.row(rows++) = obs.weight * (n.x() * P.row(2) - P.row(0));
    A.row(rows++) = obs.weight * (n.y() * P.row(2) - P.row(1));
  }
  if (rows < 4) return std::nullopt;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A.topRows(rows), Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  if (std::abs(X(3)) < 1e-12) return std::nullopt;  // point at infinity
  const Eigen::Vector3d p = X.head<3>() / X(3);
  for (const PointObservation& obs : observations) {
    if (obs.camera == nullptr || !(obs.weight > 0)) continue;
    if ((obs.camera->cam_from_world * p).z() <= Camera::kMinDepthM) return std::nullopt;
  }
  return p;
}

}  // namespace stagecap
