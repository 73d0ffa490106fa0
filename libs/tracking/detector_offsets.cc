#include "tracking/detector_offsets.h"

#include <algorithm>
#include <fstream>

#include <ceres/ceres.h>
#include <fmt/format.h>

#include "core/check.h"
#include "core/yaml_map.h"

namespace stagecap {

bool DetectorOffsetFitOptions::Check() const {
  return huber_px > 0 && prior_sigma_m > 0 && min_observations >= 1;
}

namespace {

struct Observation {
  const Camera* camera;
  Eigen::Vector3d p_world;
  Eigen::Matrix3d R_world;
  Eigen::Vector2d uv;
  double weight;
};

struct Reprojection {
  const Observation* obs;
  bool operator()(const double* o, double* r) const {
    const Eigen::Vector3d p = obs->p_world + obs->R_world * Eigen::Vector3d(o[0], o[1], o[2]);
    const auto uv = obs->camera->Project(p);
    if (!uv) return false;
    r[0] = obs->weight * ((*uv)(0) - obs->uv(0));
    r[1] = obs->weight * ((*uv)(1) - obs->uv(1));
    return true;
  }
};

struct Prior {
  double inv_sigma;
  template <typename T>
  bool operator()(const T* o, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = o[i] * T(inv_sigma);
    return true;
  }
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

DetectorJointOffsets FitDetectorOffsets(const Skeleton& sk, const std::vector<Camera>& cameras,
                                        const std::vector<Eigen::VectorXd>& dofs,
                                        const std::vector<std::vector<ViewDetections>>& detections,
                                        const DetectorOffsetFitOptions& options,
                                        DetectorOffsetReport* report) {
  STAGECAP_CHECK(options.Check());
  STAGECAP_CHECK(detections.size() == cameras.size());
  std::vector<SkeletonState> states;
  states.reserve(dofs.size());
  for (const Eigen::VectorXd& q : dofs) states.push_back(sk.ForwardKinematics(q));
  DetectorJointOffsets out = ZeroDetectorOffsets();
  if (report) report->joints.clear();
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    const int joint = sk.CanonicalIndex(static_cast<CanonicalJoint>(k));
    std::vector<Observation> obs;
    for (size_t v = 0; v < cameras.size(); ++v) {
      for (size_t f = 0; f < states.size() && f < detections[v].size(); ++f) {
        const double c = detections[v][f].confidence[k];
        if (c < options.min_confidence) continue;
        obs.push_back({&cameras[v], states[f].world_p[joint], states[f].world_R[joint],
                       detections[v][f].uv[k], std::sqrt(c)});
      }
    }
    double o[3] = {0, 0, 0};
    auto errors = [&] {
      std::vector<double> e;
      for (const Observation& ob : obs) {
        double r[2];
        if (Reprojection{&ob}(o, r)) e.push_back(std::hypot(r[0], r[1]) / ob.weight);
      }
      return e;
    };
    DetectorOffsetReport::Joint rj;
    rj.name = std::string(JointName(static_cast<CanonicalJoint>(k)));
    rj.observations = static_cast<int>(obs.size());
    rj.median_before_px = Median(errors());
    if (static_cast<int>(obs.size()) >= options.min_observations) {
      ceres::Problem problem;
      for (const Observation& ob : obs) {
        problem.AddResidualBlock(
            new ceres::NumericDiffCostFunction<Reprojection, ceres::CENTRAL, 2, 3>(
                new Reprojection{&ob}),
            new ceres::HuberLoss(options.huber_px), o);
      }
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<Prior, 3, 3>(new Prior{1.0 / options.prior_sigma_m}),
          nullptr, o);
      ceres::Solver::Options so;
      so.max_num_iterations = 50;
      so.linear_solver_type = ceres::DENSE_QR;
      so.logging_type = ceres::SILENT;
      ceres::Solver::Summary summary;
      ceres::Solve(so, &problem, &summary);
      out[k] = Eigen::Vector3d(o[0], o[1], o[2]);
    }
    rj.median_after_px = Median(errors());
    rj.offset_m = out[k];
    if (report) report->joints.push_back(rj);
  }
  return out;
}

DetectorJointOffsets LoadDetectorOffsets(const std::filesystem::path& path) {
  YamlMap root = YamlMap::Load(path);
  root.Get<std::string>("detector", "");
  root.Get<std::string>("source", "");
  DetectorJointOffsets out = ZeroDetectorOffsets();
  YamlMap offsets = root.Map("offsets");
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    const std::string name(JointName(static_cast<CanonicalJoint>(k)));
    if (!offsets.Has(name)) continue;
    const auto v = offsets.Get<std::vector<double>>(name, {});
    if (v.size() != 3) offsets.Fail(name, "expected [x, y, z] in metres");
    out[k] = Eigen::Vector3d(v[0], v[1], v[2]);
    if (out[k].norm() > 0.5) offsets.Fail(name, "offset longer than 0.5 m");
  }
  offsets.Finish();
  root.Finish();
  return out;
}

void SaveDetectorOffsets(const std::filesystem::path& path, const DetectorJointOffsets& offsets,
                         const std::string& detector, const std::string& source) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write", path.string()));
  out << "# Detector joint offsets (stagecap detect-offsets): where the detector's 2D points\n"
         "# sit relative to stagecap's joints, in each joint's frame, metres\n"
         "# (libs/tracking/detector_offsets.h). Use: stagecap track --detection-offsets FILE.\n";
  out << fmt::format("detector: \"{}\"\nsource: \"{}\"\noffsets:\n", detector, source);
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    out << fmt::format("  {}: [{:.4f}, {:.4f}, {:.4f}]\n",
                       JointName(static_cast<CanonicalJoint>(k)), offsets[k].x(), offsets[k].y(),
                       offsets[k].z());
  }
  if (!out) throw std::runtime_error(fmt::format("{}: write failed", path.string()));
}

}  // namespace stagecap
