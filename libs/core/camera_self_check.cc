#include "core/camera_self_check.h"

#include <algorithm>
#include <random>

#include "core/calibration_io.h"
#include "core/options.h"
#include "core/triangulation.h"

namespace stagecap {
namespace {

// Relative error of the analytic Jacobian against central differences.
double JacobianRelativeError(const Camera& camera, const Eigen::Vector3d& p_world) {
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, 3> J;
  if (!camera.ProjectWithJacobian(p_world, &uv, &J)) return 0.0;
  Eigen::Matrix<double, 2, 3> J_fd;
  const double h = 1e-5;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    dp(k) = h;
    J_fd.col(k) = (*camera.Project(p_world + dp) - *camera.Project(p_world - dp)) / (2 * h);
  }
  return (J - J_fd).norm() / std::max(J.norm(), 1e-12);
}

bool SameCamera(const Camera& a, const Camera& b) {
  return a.name == b.name && a.width == b.width && a.height == b.height && a.fx == b.fx &&
         a.fy == b.fy && a.cx == b.cx && a.cy == b.cy && a.distortion == b.distortion &&
         a.model == b.model && a.cam_from_world.translation == b.cam_from_world.translation &&
         // Compare matrices: at an angle of pi, r and -r are the same rotation.
         (a.cam_from_world.RotationMatrix() - b.cam_from_world.RotationMatrix())
                 .cwiseAbs()
                 .maxCoeff() < 1e-14;
}

}  // namespace

CameraSelfCheckOptions::CameraSelfCheckOptions() {
  ring.distortion = {-0.12, 0.03, 0.0008, -0.0005, 0.0};
}

bool CameraSelfCheckOptions::Check() const {
  STAGECAP_CHECK_OPTION(ring.Check());
  STAGECAP_CHECK_OPTION_GT(num_points, 0);
  STAGECAP_CHECK_OPTION_GT(volume_half_extent_m, 0.0);
  return true;
}

CameraSelfCheckReport RunCameraSelfCheck(const CameraSelfCheckOptions& options) {
  ThrowIfInvalid(options, "CameraSelfCheckOptions");
  const std::vector<Camera> cameras = MakeCameraRing(options.ring);
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> uniform(-options.volume_half_extent_m,
                                                 options.volume_half_extent_m);
  std::vector<Eigen::Vector3d> points(options.num_points);
  for (auto& p : points) {
    // One draw a statement: a call's argument order is unspecified (GCC draws the
    // last first, Clang the first); this is GCC's order, so sessions stay the same.
    const double z = uniform(rng), y = uniform(rng), x = uniform(rng);
    p = options.ring.look_at_world + Eigen::Vector3d(x, y, z);
  }

  CameraSelfCheckReport report;
  for (const Camera& camera : cameras) {
    CameraSelfCheckReport::PerCamera pc;
    pc.name = camera.name;
    int visible = 0;
    for (const Eigen::Vector3d& p : points) {
      const auto uv = camera.Project(p);
      if (!uv) continue;
      if (camera.IsInImage(*uv)) ++visible;
      const Ray3d ray = camera.CastRay(*uv);
      const Eigen::Vector3d d = p - ray.origin_world;
      const double off_ray = (d - d.dot(ray.direction_world) * ray.direction_world).norm();
      pc.max_ray_error_m = std::max(pc.max_ray_error_m, off_ray);
      pc.max_jacobian_rel_error =
          std::max(pc.max_jacobian_rel_error, JacobianRelativeError(camera, p));
    }
    pc.visible_fraction = static_cast<double>(visible) / points.size();
    report.cameras.push_back(pc);
  }

  for (const Eigen::Vector3d& p : points) {
    std::vector<PointObservation> obs;
    for (const Camera& camera : cameras) {
      if (auto uv = camera.Project(p)) obs.push_back({&camera, *uv, 1.0});
    }
    if (auto x = TriangulateDlt(obs)) {
      report.max_triangulation_error_m =
          std::max(report.max_triangulation_error_m, (*x - p).norm());
    } else {
      report.max_triangulation_error_m = std::numeric_limits<double>::infinity();
    }
  }

  const std::vector<Camera> reread =
      ParseCalibrationToml(FormatCalibrationToml(cameras), "<self-check>");
  report.toml_round_trip_ok =
      reread.size() == cameras.size() &&
      std::equal(cameras.begin(), cameras.end(), reread.begin(), SameCamera);

  report.passed = report.toml_round_trip_ok &&
                  report.max_triangulation_error_m <= options.max_triangulation_error_m;
  for (const auto& pc : report.cameras) {
    report.passed = report.passed && pc.max_ray_error_m <= options.max_ray_error_m &&
                    pc.max_jacobian_rel_error <= options.max_jacobian_rel_error &&
                    pc.visible_fraction > 0.5;
  }
  return report;
}

}  // namespace stagecap
