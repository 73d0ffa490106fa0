#include "tracking/triangulate.h"

#include <cmath>

#include "core/options.h"
#include "core/triangulation.h"

namespace stagecap {

bool RobustTriangulationOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(min_confidence, 0.0);
  STAGECAP_CHECK_OPTION_LE(min_confidence, 1.0);
  STAGECAP_CHECK_OPTION_GT(inlier_px, 0.0);
  STAGECAP_CHECK_OPTION_GE(min_views, 2);
  return true;
}

std::optional<TriangulatedJoint> TriangulateRobust(const std::vector<Camera>& cameras,
                                                   const std::vector<Eigen::Vector2d>& uv,
                                                   const std::vector<double>& confidence,
                                                   const RobustTriangulationOptions& o) {
  std::vector<int> usable;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (confidence[c] >= o.min_confidence && confidence[c] > 0)
      usable.push_back(static_cast<int>(c));
  }
  if (static_cast<int>(usable.size()) < o.min_views) return std::nullopt;
  auto errors = [&](const Eigen::Vector3d& p, std::vector<int>* inliers, double* sum) {
    inliers->clear();
    *sum = 0;
    for (int c : usable) {
      const auto proj = cameras[c].Project(p);
      if (!proj) continue;
      const double e = (*proj - uv[c]).norm();
      if (e < o.inlier_px) {
        inliers->push_back(c);
        *sum += e;
      }
    }
  };
  std::vector<int> best_inliers, inliers;
  double best_sum = 0;
  for (size_t a = 0; a < usable.size(); ++a) {
    for (size_t b = a + 1; b < usable.size(); ++b) {
      const auto p = TriangulateDlt(
          {{&cameras[usable[a]], uv[usable[a]], 1.0}, {&cameras[usable[b]], uv[usable[b]], 1.0}});
      if (!p) continue;
      double sum = 0;
      errors(*p, &inliers, &sum);
      if (inliers.size() > best_inliers.size() ||
          (inliers.size() == best_inliers.size() && sum < best_sum)) {
        best_inliers = inliers;
        best_sum = sum;
      }
    }
  }
  if (static_cast<int>(best_inliers.size()) < o.min_views) return std::nullopt;
  std::vector<PointObservation> obs;
  for (int c : best_inliers) obs.push_back({&cameras[c], uv[c], confidence[c]});
  const auto p = TriangulateDlt(obs);
  if (!p) return std::nullopt;
  TriangulatedJoint out;
  out.p_world = *p;
  double sum = 0;
  errors(*p, &inliers, &sum);
  if (static_cast<int>(inliers.size()) < o.min_views) return std::nullopt;
  out.inliers = static_cast<int>(inliers.size());
  out.mean_error_px = sum / inliers.size();
  return out;
}

std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints> TriangulateFrame(
    const std::vector<Camera>& cameras, const std::vector<ViewDetections>& views,
    const RobustTriangulationOptions& o) {
  ThrowIfInvalid(o, "RobustTriangulationOptions");
  std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints> out;
  std::vector<Eigen::Vector2d> uv(cameras.size());
  std::vector<double> conf(cameras.size());
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    for (size_t c = 0; c < cameras.size(); ++c) {
      uv[c] = views[c].uv[k];
      conf[c] = views[c].confidence[k];
    }
    out[k] = TriangulateRobust(cameras, uv, conf, o);
  }
  return out;
}

bool JointFilterOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(min_cutoff_hz, 0.0);
  STAGECAP_CHECK_OPTION_GE(beta, 0.0);
  STAGECAP_CHECK_OPTION_GT(derivative_cutoff_hz, 0.0);
  return true;
}

JointFilter::JointFilter(const JointFilterOptions& options)
    : filter_({options.min_cutoff_hz, options.beta, options.derivative_cutoff_hz}) {
  ThrowIfInvalid(options, "JointFilterOptions");
}

CanonicalTargets TriangulatedTargets(
    const std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints>& joints,
    int min_inliers, int* count) {
  CanonicalTargets targets;
  int n = 0;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    if (!joints[k] || joints[k]->inliers < min_inliers) continue;
    targets[k].p_world = joints[k]->p_world;
    targets[k].weight = 1;
    ++n;
  }
  if (count) *count = n;
  return targets;
}

}  // namespace stagecap
