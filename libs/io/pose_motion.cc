#include "io/pose_motion.h"

#include <cmath>
#include <map>

namespace stagecap {
namespace {

// frame -> position of `joint` (frames that have it).
std::map<std::int64_t, Eigen::Vector3d> Track(const std::vector<PoseFrame>& poses,
                                              const std::string& joint) {
  std::map<std::int64_t, Eigen::Vector3d> t;
  for (const PoseFrame& p : poses) {
    const auto it = p.joints.find(joint);
    if (it != p.joints.end()) t[p.frame] = it->second;
  }
  return t;
}

}  // namespace

std::optional<double> MeanAccelerationMm(const std::vector<PoseFrame>& poses,
                                         const std::string& joint) {
  const auto track = Track(poses, joint);
  double sum = 0;
  int n = 0;
  for (const auto& [f, p] : track) {
    const auto a = track.find(f - 1), c = track.find(f + 1);
    if (a == track.end() || c == track.end()) continue;
    sum += (c->second - 2 * p + a->second).norm();
    ++n;
  }
  if (n == 0) return std::nullopt;
  return 1000 * sum / n;
}

std::optional<double> LagFrames(const std::vector<PoseFrame>& estimate,
                                const std::vector<PoseFrame>& reference, const std::string& joint,
                                int max_lag) {
  auto centred = [&](const std::vector<PoseFrame>& poses) {
    auto t = Track(poses, joint);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& [f, p] : t) mean += p;
    if (!t.empty()) mean /= static_cast<double>(t.size());
    for (auto& [f, p] : t) p -= mean;
    return t;
  };
  const auto te = centred(estimate), tr = centred(reference);
  // Normalised correlation at lag k: estimate at t + k against reference at t.
  auto correlation = [&](int k, int* pairs) {
    double dot = 0, ee = 0, rr = 0;
    *pairs = 0;
    for (const auto& [f, r] : tr) {
      const auto e = te.find(f + k);
      if (e == te.end()) continue;
      dot += e->second.dot(r);
      ee += e->second.squaredNorm();
      rr += r.squaredNorm();
      ++*pairs;
    }
    return ee > 0 && rr > 0 ? dot / std::sqrt(ee * rr) : 0.0;
  };
  std::vector<double> c(2 * max_lag + 1);
  int best = -1;
  for (int k = -max_lag; k <= max_lag; ++k) {
    int pairs = 0;
    c[k + max_lag] = correlation(k, &pairs);
    if (pairs < 10) continue;
    if (best < 0 || c[k + max_lag] > c[best]) best = k + max_lag;
  }
  if (best < 0) return std::nullopt;
  double lag = best - max_lag;
  if (best > 0 && best < 2 * max_lag) {
    const double a = c[best - 1], b = c[best], d = c[best + 1];
    const double denom = a - 2 * b + d;
    if (denom < 0) lag += 0.5 * (a - d) / denom;
  }
  return lag;
}

}  // namespace stagecap
