#include "calibration/bundle_adjustment.h"

#include <chrono>
#include <cmath>

#include <Eigen/SVD>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "core/check.h"

namespace stagecap {
namespace {

// Pose block: [angle-axis (3), translation (3)] of cam_from_world.
std::array<double, 6> ToBlock(const Rigid3d& t) {
  const Eigen::Vector3d r = t.RotationRodrigues();
  return {r.x(), r.y(), r.z(), t.translation.x(), t.translation.y(), t.translation.z()};
}

Rigid3d FromBlock(const std::array<double, 6>& b) {
  return Rigid3d::FromRodrigues(Eigen::Vector3d(b[0], b[1], b[2]),
                                Eigen::Vector3d(b[3], b[4], b[5]));
}

struct PointCost {
  PointCost(const Eigen::Vector2d& xn, double fx, double fy, double w)
      : xn_(xn), fx_(fx * w), fy_(fy * w) {}
  template <typename T>
  bool operator()(const T* pose, const T* point, T* r) const {
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    p[0] += pose[3];
    p[1] += pose[4];
    p[2] += pose[5];
    if (p[2] < T(1e-9)) p[2] = T(1e-9);
    r[0] = T(fx_) * (p[0] / p[2] - T(xn_.x()));
    r[1] = T(fy_) * (p[1] / p[2] - T(xn_.y()));
    return true;
  }
  Eigen::Vector2d xn_;
  double fx_, fy_;
};

struct BoardCost {
  BoardCost(const Eigen::Vector2d& xn, const Eigen::Vector3d& corner, double fx, double fy)
      : xn_(xn), corner_(corner), fx_(fx), fy_(fy) {}
  template <typename T>
  bool operator()(const T* cam, const T* board, T* r) const {
    const T c[3] = {T(corner_.x()), T(corner_.y()), T(corner_.z())};
    T pw[3], p[3];
    ceres::AngleAxisRotatePoint(board, c, pw);
    pw[0] += board[3];
    pw[1] += board[4];
    pw[2] += board[5];
    ceres::AngleAxisRotatePoint(cam, pw, p);
    p[0] += cam[3];
    p[1] += cam[4];
    p[2] += cam[5];
    if (p[2] < T(1e-9)) p[2] = T(1e-9);
    r[0] = T(fx_) * (p[0] / p[2] - T(xn_.x()));
    r[1] = T(fy_) * (p[1] / p[2] - T(xn_.y()));
    return true;
  }
  Eigen::Vector2d xn_;
  Eigen::Vector3d corner_;
  double fx_, fy_;
};

// Distance between two camera centres (C = -R^T t) held at d0.
struct DistanceCost {
  DistanceCost(double d0, double weight) : d0_(d0), w_(weight) {}
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    T ca[3], cb[3], ra[3] = {-a[0], -a[1], -a[2]}, rb[3] = {-b[0], -b[1], -b[2]};
    ceres::AngleAxisRotatePoint(ra, a + 3, ca);
    ceres::AngleAxisRotatePoint(rb, b + 3, cb);
    const T dx = ca[0] - cb[0], dy = ca[1] - cb[1], dz = ca[2] - cb[2];
    r[0] = T(w_) * (ceres::sqrt(dx * dx + dy * dy + dz * dz + T(1e-12)) - T(d0_));
    return true;
  }
  double d0_, w_;
};

double Rms(ceres::Problem& problem, int n) {
  double cost = 0;
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = false;
  problem.Evaluate(eo, &cost, nullptr, nullptr, nullptr);
  return n > 0 ? std::sqrt(2.0 * cost / n) : 0.0;
}

BundleAdjustmentSummary Solve(ceres::Problem& problem, int n_obs,
                              const BundleAdjustmentOptions& options, bool schur) {
  BundleAdjustmentSummary s;
  s.observations = n_obs;
  s.initial_rms_px = Rms(problem, n_obs);
  ceres::Solver::Options so;
  so.linear_solver_type = schur ? ceres::DENSE_SCHUR : ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.num_threads = options.num_threads;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(so, &problem, &summary);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.iterations = static_cast<int>(summary.iterations.size());
  s.converged = summary.termination_type == ceres::CONVERGENCE;
  s.final_rms_px = Rms(problem, n_obs);
  return s;
}

}  // namespace

bool BundleAdjustmentOptions::Check() const {
  return max_iterations >= 1 && function_tolerance > 0 && num_threads >= 1 &&
         scale_anchor_a >= -1 && scale_anchor_b >= -1;
}

BundleAdjustmentSummary BundleAdjustPoints(std::vector<Camera>& cameras,
                                           std::vector<Eigen::Vector3d>& points,
                                           const std::vector<PointObservation2d>& observations,
                                           const std::set<int>& fixed_cameras,
                                           const BundleAdjustmentOptions& options) {
  STAGECAP_CHECK(options.Check());
  std::vector<std::array<double, 6>> poses(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) poses[c] = ToBlock(cameras[c].cam_from_world);
  ceres::Problem problem;
  std::vector<bool> cam_used(cameras.size(), false);
  for (const PointObservation2d& o : observations) {
    STAGECAP_CHECK(o.camera >= 0 && o.camera < static_cast<int>(cameras.size()));
    STAGECAP_CHECK(o.point >= 0 && o.point < static_cast<int>(points.size()));
    const Camera& cam = cameras[o.camera];
    const Eigen::Vector2d xn = cam.NormalizedFromImage(o.uv);
    auto* cost = new ceres::AutoDiffCostFunction<PointCost, 2, 6, 3>(
        new PointCost(xn, cam.fx, cam.fy, o.weight));
    ceres::LossFunction* loss =
        options.loss_px > 0 ? new ceres::HuberLoss(options.loss_px) : nullptr;
    problem.AddResidualBlock(cost, loss, poses[o.camera].data(), points[o.point].data());
    cam_used[o.camera] = true;
  }
  BundleAdjustmentSummary s;
  if (observations.empty()) return s;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (cam_used[c] && fixed_cameras.count(static_cast<int>(c))) {
      problem.SetParameterBlockConstant(poses[c].data());
    }
  }
  const int a = options.scale_anchor_a, b = options.scale_anchor_b;
  if (a >= 0 && b >= 0 && a != b && a < static_cast<int>(cameras.size()) &&
      b < static_cast<int>(cameras.size()) && cam_used[a] && cam_used[b]) {
    const double d0 = (cameras[a].CenterWorld() - cameras[b].CenterWorld()).norm();
    // Not an observation: its residual stays out of the RMS (it is ~0 anyway).
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DistanceCost, 1, 6, 6>(
                                 new DistanceCost(d0, cameras[a].fx / std::max(d0, 1e-9))),
                             nullptr, poses[a].data(), poses[b].data());
  }
  // Points first in the elimination order (Schur complement on cameras).
  s = Solve(problem, static_cast<int>(observations.size()), options, true);
  int n_cams = 0;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!cam_used[c]) continue;
    ++n_cams;
    cameras[c].cam_from_world = FromBlock(poses[c]);
  }
  std::set<int> pts;
  for (const auto& o : observations) pts.insert(o.point);
  s.cameras = n_cams;
  s.points = static_cast<int>(pts.size());
  s.observations = static_cast<int>(observations.size());
  return s;
}

BundleAdjustmentSummary BundleAdjustBoards(std::vector<Camera>& cameras,
                                           std::vector<Rigid3d>& world_from_boards,
                                           const std::vector<BoardObservation2d>& observations,
                                           const std::set<int>& fixed_cameras,
                                           const std::set<int>& fixed_boards,
                                           const BundleAdjustmentOptions& options) {
  STAGECAP_CHECK(options.Check());
  std::vector<std::array<double, 6>> poses(cameras.size()), boards(world_from_boards.size());
  for (size_t c = 0; c < cameras.size(); ++c) poses[c] = ToBlock(cameras[c].cam_from_world);
  for (size_t b = 0; b < boards.size(); ++b) boards[b] = ToBlock(world_from_boards[b]);
  ceres::Problem problem;
  std::vector<bool> cam_used(cameras.size(), false), board_used(boards.size(), false);
  for (const BoardObservation2d& o : observations) {
    STAGECAP_CHECK(o.camera >= 0 && o.camera < static_cast<int>(cameras.size()));
    STAGECAP_CHECK(o.board >= 0 && o.board < static_cast<int>(boards.size()));
    const Camera& cam = cameras[o.camera];
    auto* cost = new ceres::AutoDiffCostFunction<BoardCost, 2, 6, 6>(
        new BoardCost(cam.NormalizedFromImage(o.uv), o.corner_board, cam.fx, cam.fy));
    ceres::LossFunction* loss =
        options.loss_px > 0 ? new ceres::HuberLoss(options.loss_px) : nullptr;
    problem.AddResidualBlock(cost, loss, poses[o.camera].data(), boards[o.board].data());
    cam_used[o.camera] = true;
    board_used[o.board] = true;
  }
  BundleAdjustmentSummary s;
  if (observations.empty()) return s;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (cam_used[c] && fixed_cameras.count(static_cast<int>(c))) {
      problem.SetParameterBlockConstant(poses[c].data());
    }
  }
  for (size_t b = 0; b < boards.size(); ++b) {
    if (board_used[b] && fixed_boards.count(static_cast<int>(b))) {
      problem.SetParameterBlockConstant(boards[b].data());
    }
  }
  s = Solve(problem, static_cast<int>(observations.size()), options, true);
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (cam_used[c]) cameras[c].cam_from_world = FromBlock(poses[c]);
    s.cameras += cam_used[c] ? 1 : 0;
  }
  for (size_t b = 0; b < boards.size(); ++b) {
    if (board_used[b]) world_from_boards[b] = FromBlock(boards[b]);
    s.points += board_used[b] ? 1 : 0;
  }
  return s;
}

std::optional<Eigen::Vector3d> TriangulateNormalized(const std::vector<Rigid3d>& poses,
                                                     const std::vector<Eigen::Vector2d>& xn) {
  STAGECAP_CHECK(poses.size() == xn.size());
  if (poses.size() < 2) return std::nullopt;
  Eigen::MatrixXd a(2 * poses.size(), 4);
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Matrix<double, 3, 4> p = poses[i].ToMatrix();
    a.row(2 * i) = xn[i].x() * p.row(2) - p.row(0);
    a.row(2 * i + 1) = xn[i].y() * p.row(2) - p.row(1);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return std::nullopt;
  const Eigen::Vector3d x = h.head<3>() / h(3);
  for (const Rigid3d& p : poses) {
    if ((p * x).z() <= 0) return std::nullopt;
  }
  return x;
}

Similarity3d AlignSimilarity(const std::vector<Eigen::Vector3d>& src,
                             const std::vector<Eigen::Vector3d>& dst) {
  STAGECAP_CHECK(src.size() == dst.size() && src.size() >= 3);
  Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
  for (size_t i = 0; i < src.size(); ++i) {
    a.col(i) = src[i];
    b.col(i) = dst[i];
  }
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, true);
  Similarity3d s;
  const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sr.determinant());
  s.rotation = sr / s.scale;
  s.translation = m.topRightCorner<3, 1>();
  return s;
}

void TransformCameras(const Similarity3d& new_from_old, std::vector<Camera>& cameras) {
  for (Camera& c : cameras) {
    // p_cam = R (p_old) + t, p_old = R_s^T (p_new - t_s) / s
    // => p_cam = R R_s^T p_new / s - R R_s^T t_s / s + t; rescale the camera frame by s.
    const Eigen::Matrix3d r = c.cam_from_world.RotationMatrix() * new_from_old.rotation.transpose();
    const Eigen::Vector3d t =
        c.cam_from_world.translation * new_from_old.scale - r * new_from_old.translation;
    c.cam_from_world = Rigid3d(r, t);
  }
}

CalibrationComparison CompareExtrinsics(const std::vector<Camera>& estimate,
                                        const std::vector<Camera>& truth, bool similarity) {
  STAGECAP_CHECK(estimate.size() == truth.size());
  CalibrationComparison out;
  std::vector<Eigen::Vector3d> src, dst;
  for (size_t i = 0; i < estimate.size(); ++i) {
    src.push_back(estimate[i].CenterWorld());
    dst.push_back(truth[i].CenterWorld());
  }
  if (similarity && estimate.size() >= 3) out.truth_from_estimate = AlignSimilarity(src, dst);
  const Eigen::Vector3d up = out.truth_from_estimate.rotation * Eigen::Vector3d::UnitZ();
  out.up_error_deg = std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180.0 / M_PI;
  std::vector<Camera> aligned = estimate;
  TransformCameras(out.truth_from_estimate, aligned);
  for (size_t i = 0; i < estimate.size(); ++i) {
    CameraPoseError e;
    e.name = truth[i].name;
    e.center_error_m = (aligned[i].CenterWorld() - truth[i].CenterWorld()).norm();
    const Eigen::Matrix3d d = aligned[i].cam_from_world.RotationMatrix() *
                              truth[i].cam_from_world.RotationMatrix().transpose();
    e.rotation_error_deg = std::acos(std::clamp((d.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI;
    out.max_center_error_m = std::max(out.max_center_error_m, e.center_error_m);
    out.max_rotation_error_deg = std::max(out.max_rotation_error_deg, e.rotation_error_deg);
    out.cameras.push_back(e);
  }
  return out;
}

}  // namespace stagecap
