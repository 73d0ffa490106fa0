#include "tracking/skeleton_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>

#include <Eigen/Dense>

#include "core/options.h"

namespace stagecap {
namespace {

using CJ = CanonicalJoint;

const PointTarget& T(const CanonicalTargets& t, CJ j) { return t[static_cast<int>(j)]; }

double Cost(const Skeleton& sk, const CanonicalTargets& targets, const Eigen::VectorXd& dofs,
            const Eigen::VectorXd& initial, double prior_weight, double* data_cost = nullptr) {
  const SkeletonState s = sk.ForwardKinematics(dofs);
  double c = 0;
  for (int j = 0; j < kNumCanonicalJoints; ++j) {
    if (targets[j].weight <= 0) continue;
    const Eigen::Vector3d& p = s.world_p[sk.CanonicalIndex(static_cast<CJ>(j))];
    c += targets[j].weight * (p - targets[j].p_world).squaredNorm();
  }
  if (data_cost) *data_cost = c;
  return c + prior_weight * (dofs - initial).squaredNorm();
}

// The root's yaw DOF (rotation about world z), -1 if the root has none.
int RootYawDof(const Skeleton& sk) {
  for (int d : sk.joint(0).dofs) {
    if (sk.dofs()[d].type == DofType::kRotation &&
        sk.dofs()[d].axis.isApprox(Eigen::Vector3d::UnitZ()))
      return d;
  }
  return -1;
}

}  // namespace

bool SkeletonFitOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(max_iterations, 0);
  STAGECAP_CHECK_OPTION_GE(prior_weight, 0.0);
  STAGECAP_CHECK_OPTION_GT(initial_damping, 0.0);
  STAGECAP_CHECK_OPTION_GE(tolerance, 0.0);
  STAGECAP_CHECK_OPTION_GE(restarts, 0);
  return true;
}

Eigen::VectorXd InitialPoseFromTargets(const Skeleton& sk, const CanonicalTargets& targets) {
  Eigen::VectorXd dofs = sk.RestPose();
  const SkeletonState rest = sk.ForwardKinematics(dofs);
  auto rest_p = [&](CJ j) { return rest.world_p[sk.CanonicalIndex(j)]; };
  const bool hips = T(targets, CJ::kLHip).weight > 0 && T(targets, CJ::kRHip).weight > 0;
  const bool shoulders =
      T(targets, CJ::kLShoulder).weight > 0 && T(targets, CJ::kRShoulder).weight > 0;
  Eigen::Vector3d offset;
  if (hips) {
    offset = 0.5 * (T(targets, CJ::kLHip).p_world + T(targets, CJ::kRHip).p_world) -
             0.5 * (rest_p(CJ::kLHip) + rest_p(CJ::kRHip));
  } else if (T(targets, CJ::kPelvis).weight > 0) {
    offset = T(targets, CJ::kPelvis).p_world - rest_p(CJ::kPelvis);
  } else {
    throw std::invalid_argument("skeleton fit: neither the pelvis nor both hips have a target");
  }
  // Left to right is +x at rest; the yaw turns it to the measured direction.
  Eigen::Vector2d across = Eigen::Vector2d::Zero();
  if (hips) {
    const Eigen::Vector3d v = T(targets, CJ::kRHip).p_world - T(targets, CJ::kLHip).p_world;
    if (v.head<2>().norm() > 1e-6) across += v.head<2>().normalized();
  }
  if (shoulders) {
    const Eigen::Vector3d v =
        T(targets, CJ::kRShoulder).p_world - T(targets, CJ::kLShoulder).p_world;
    if (v.head<2>().norm() > 1e-6) across += v.head<2>().normalized();
  }
  for (int d : sk.joint(0).dofs) {
    const Dof& dof = sk.dofs()[d];
    if (dof.type == DofType::kTx) dofs(d) = offset.x();
    if (dof.type == DofType::kTy) dofs(d) = offset.y();
    if (dof.type == DofType::kTz) dofs(d) = offset.z();
  }
  const int yaw = RootYawDof(sk);
  if (yaw >= 0 && across.norm() > 1e-6) dofs(yaw) = std::atan2(across.y(), across.x());
  return dofs;
}

SkeletonFitResult FitSkeletonToTargets(const Skeleton& sk, const CanonicalTargets& targets,
                                       const Eigen::VectorXd& initial,
                                       const SkeletonFitOptions& o) {
  ThrowIfInvalid(o, "SkeletonFitOptions");
  const int D = sk.num_dofs();
  if (initial.size() != D) throw std::invalid_argument("skeleton fit: initial pose has wrong size");
  SkeletonFitResult result;
  result.dofs = sk.ClampToLimits(initial);
  double total_w = 0;
  for (const PointTarget& t : targets) {
    if (t.weight > 0) {
      ++result.targets;
      total_w += t.weight;
    }
  }
  if (result.targets == 0) return result;
  double data = 0;
  double cost = Cost(sk, targets, result.dofs, initial, o.prior_weight, &data);
  double mu = o.initial_damping;
  Eigen::Matrix<double, 3, Eigen::Dynamic> Jp;
  for (int it = 0; it < o.max_iterations; ++it) {
    result.iterations = it + 1;
    const SkeletonState s = sk.ForwardKinematics(result.dofs);
    Eigen::MatrixXd A = o.prior_weight * Eigen::MatrixXd::Identity(D, D);
    Eigen::VectorXd g = o.prior_weight * (result.dofs - initial);
    for (int j = 0; j < kNumCanonicalJoints; ++j) {
      if (targets[j].weight <= 0) continue;
      const int joint = sk.CanonicalIndex(static_cast<CJ>(j));
      const Eigen::Vector3d r = s.world_p[joint] - targets[j].p_world;
      sk.PointJacobian(s, joint, s.world_p[joint], &Jp);
      A.noalias() += targets[j].weight * Jp.transpose() * Jp;
      g.noalias() += targets[j].weight * Jp.transpose() * r;
    }
    // Active set: a DOF at a limit whose descent direction points outside
    // stays there this iteration (a clamped step would stall LM at the box).
    for (int d = 0; d < D; ++d) {
      const Dof& dof = sk.dofs()[d];
      if (dof.type != DofType::kRotation) continue;
      const double q = result.dofs(d), span = 1e-9 * std::max(1.0, dof.max - dof.min);
      if ((q <= dof.min + span && g(d) > 0) || (q >= dof.max - span && g(d) < 0)) {
        A.row(d).setZero();
        A.col(d).setZero();
        A(d, d) = 1;
        g(d) = 0;
      }
    }
    bool accepted = false;
    while (mu < 1e10) {
      Eigen::MatrixXd M = A;
      M.diagonal() += mu * (A.diagonal().array() + 1e-9).matrix();
      const Eigen::VectorXd step = M.ldlt().solve(-g);
      const Eigen::VectorXd candidate = sk.ClampToLimits(result.dofs + step);
      double cand_data = 0;
      const double c = Cost(sk, targets, candidate, initial, o.prior_weight, &cand_data);
      if (c < cost) {
        const double decrease = (cost - c) / std::max(cost, 1e-300);
        result.dofs = candidate;
        cost = c;
        data = cand_data;
        mu = std::max(1e-12, mu * 0.3);
        accepted = true;
        if (decrease < o.tolerance) it = o.max_iterations;  // converged
        break;
      }
      mu *= 5;
    }
    if (!accepted) break;
  }
  result.rms_m = std::sqrt(data / total_w);
  return result;
}

SkeletonFitResult FitSkeletonFromScratch(const Skeleton& sk, const CanonicalTargets& targets,
                                         const SkeletonFitOptions& o) {
  const Eigen::VectorXd start = InitialPoseFromTargets(sk, targets);
  SkeletonFitResult best = FitSkeletonToTargets(sk, targets, start, o);
  const int yaw = RootYawDof(sk);
  if (yaw >= 0) {
    Eigen::VectorXd turned = start;
    turned(yaw) += M_PI;
    const SkeletonFitResult other = FitSkeletonToTargets(sk, targets, turned, o);
    if (other.rms_m < best.rms_m) best = other;
  }
  // Local minima (a limb folded the wrong way, an Euler branch): restart the
  // chain of the worst joint from random angles within its limits, keep
  // what lowers the error. Deterministic (fixed seed).
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(0, 1);
  for (int restart = 0; restart < o.restarts && best.rms_m > o.restart_above_m; ++restart) {
    const SkeletonState s = sk.ForwardKinematics(best.dofs);
    int worst = -1;
    double worst_e = 0;
    for (int j = 0; j < kNumCanonicalJoints; ++j) {
      if (targets[j].weight <= 0) continue;
      const double e =
          targets[j].weight *
          (s.world_p[sk.CanonicalIndex(static_cast<CJ>(j))] - targets[j].p_world).squaredNorm();
      if (e > worst_e) {
        worst_e = e;
        worst = j;
      }
    }
    if (worst < 0) break;
    Eigen::VectorXd start = best.dofs;
    for (int d : sk.ChainDofs(sk.CanonicalIndex(static_cast<CJ>(worst)))) {
      const Dof& dof = sk.dofs()[d];
      if (dof.type != DofType::kRotation || dof.joint == 0) continue;
      start(d) = dof.min + (dof.max - dof.min) * (0.15 + 0.7 * u(rng));
    }
    const SkeletonFitResult r = FitSkeletonToTargets(sk, targets, start, o);
    if (r.rms_m < best.rms_m) best = r;
  }
  return best;
}

CanonicalTargets TargetsFromPoseFrame(const PoseFrame& pose) {
  CanonicalTargets t;
  for (const auto& [name, p] : pose.joints) {
    const auto j = CanonicalJointFromName(name);
    if (!j) continue;
    t[static_cast<int>(*j)].p_world = p;
    t[static_cast<int>(*j)].weight = 1;
  }
  return t;
}

std::vector<Eigen::VectorXd> FitSkeletonToPoseSequence(const Skeleton& sk,
                                                       const std::vector<PoseFrame>& poses,
                                                       std::int64_t num_frames,
                                                       const SkeletonFitOptions& o,
                                                       double* median_rms_m) {
  std::vector<const PoseFrame*> by_frame(std::max<std::int64_t>(0, num_frames), nullptr);
  for (const PoseFrame& p : poses) {
    if (p.frame >= 0 && p.frame < num_frames) by_frame[p.frame] = &p;
  }
  std::vector<Eigen::VectorXd> out(by_frame.size());
  std::vector<double> rms;
  std::optional<Eigen::VectorXd> previous;
  auto fittable = [](const CanonicalTargets& t) {
    int n = 0;
    for (const PointTarget& p : t) n += p.weight > 0;
    const bool root =
        (t[static_cast<int>(CJ::kLHip)].weight > 0 && t[static_cast<int>(CJ::kRHip)].weight > 0) ||
        t[static_cast<int>(CJ::kPelvis)].weight > 0;
    return root && n >= 6;
  };
  for (size_t f = 0; f < by_frame.size(); ++f) {
    if (!by_frame[f]) continue;
    const CanonicalTargets t = TargetsFromPoseFrame(*by_frame[f]);
    if (!fittable(t)) continue;
    SkeletonFitResult r;
    if (previous) {
      r = FitSkeletonToTargets(sk, t, *previous, o);
      if (r.rms_m > 4 * o.restart_above_m) {
        const SkeletonFitResult fresh = FitSkeletonFromScratch(sk, t, o);
        if (fresh.rms_m < r.rms_m) r = fresh;
      }
    } else {
      r = FitSkeletonFromScratch(sk, t, o);
    }
    out[f] = r.dofs;
    previous = r.dofs;
    rms.push_back(r.rms_m);
  }
  if (!previous) throw std::invalid_argument("skeleton fit: no frame has enough joints to fit");
  // Fill gaps: before the first fitted frame with it, later ones with the previous.
  Eigen::VectorXd last;
  for (size_t f = 0; f < out.size(); ++f) {
    if (out[f].size() == 0) continue;
    last = out[f];
    break;
  }
  for (auto& q : out) {
    if (q.size() == 0) {
      q = last;
    } else {
      last = q;
    }
  }
  if (median_rms_m) {
    std::nth_element(rms.begin(), rms.begin() + rms.size() / 2, rms.end());
    *median_rms_m = rms[rms.size() / 2];
  }
  return out;
}

Skeleton FitBoneLengthsToTargets(const Skeleton& skeleton,
                                 const std::vector<CanonicalTargets>& frames, int min_frames,
                                 BoneLengthReport* report) {
  Skeleton out = skeleton;
  const SkeletonState rest = skeleton.ForwardKinematics(skeleton.RestPose());
  auto idx = [&](CJ j) { return skeleton.CanonicalIndex(j); };
  auto rest_p = [&](CJ j) { return rest.world_p[idx(j)]; };
  // A quantile (the median by default) of the measured distance between two
  // canonical joints (or midpoints) over the frames.
  auto measure = [&](auto&& point_of, int* count, double quantile = 0.5) {
    std::vector<double> d;
    for (const CanonicalTargets& f : frames) {
      Eigen::Vector3d a, b;
      if (point_of(f, &a, &b)) d.push_back((a - b).norm());
    }
    *count = static_cast<int>(d.size());
    if (d.empty()) return std::numeric_limits<double>::quiet_NaN();
    const size_t k = std::min(d.size() - 1, static_cast<size_t>(quantile * d.size()));
    std::nth_element(d.begin(), d.begin() + k, d.end());
    return d[k];
  };
  auto pair_of = [&](CJ a, CJ b) {
    return [a, b](const CanonicalTargets& f, Eigen::Vector3d* pa, Eigen::Vector3d* pb) {
      if (T(f, a).weight <= 0 || T(f, b).weight <= 0) return false;
      *pa = T(f, a).p_world;
      *pb = T(f, b).p_world;
      return true;
    };
  };
  // Per joint offset, a per-axis scale; NaN = not yet measured.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Eigen::Vector3d> scale(skeleton.num_joints(), Eigen::Vector3d::Constant(nan));
  std::vector<double> ratios;
  BoneLengthReport local;
  auto record = [&](const std::string& name, double rest_m, double measured, int count) {
    if (count < min_frames || !(measured > 0) || rest_m <= 0) return nan;
    const double ratio = measured / rest_m;
    ratios.push_back(ratio);
    local.segments.push_back({name, rest_m, measured, count});
    return ratio;
  };
  // Limb segments: left and right averaged; every offset on the chain from
  // the upper joint (exclusive) to the lower one (inclusive) scales.
  const std::pair<CJ, CJ> limbs[][2] = {
      {{CJ::kLShoulder, CJ::kLElbow}, {CJ::kRShoulder, CJ::kRElbow}},
      {{CJ::kLElbow, CJ::kLWrist}, {CJ::kRElbow, CJ::kRWrist}},
      {{CJ::kLHip, CJ::kLKnee}, {CJ::kRHip, CJ::kRKnee}},
      {{CJ::kLKnee, CJ::kLAnkle}, {CJ::kRKnee, CJ::kRAnkle}},
      {{CJ::kLAnkle, CJ::kLToe}, {CJ::kRAnkle, CJ::kRToe}},
      {{CJ::kNeck, CJ::kHead}, {CJ::kNeck, CJ::kHead}}};
  for (const auto& limb : limbs) {
    double sum = 0;
    int n = 0, count_total = 0;
    for (const auto& [a, b] : limb) {
      int count = 0;
      const double m = measure(pair_of(a, b), &count);
      if (count >= min_frames) {
        sum += m;
        ++n;
        count_total += count;
      }
      if (a == CJ::kNeck) break;  // not a pair
    }
    const auto [a, b] = limb[0];
    const double rest_m = (rest_p(a) - rest_p(b)).norm();
    const double ratio = record(std::string(JointName(a)) + "-" + std::string(JointName(b)), rest_m,
                                n ? sum / n : nan, n ? count_total / n : 0);
    if (std::isnan(ratio)) continue;
    for (const auto& [ua, lb] : limb) {
      for (int j = idx(lb); j >= 0 && j != idx(ua); j = skeleton.joint(j).parent)
        scale[j].setConstant(ratio);
      if (ua == CJ::kNeck) break;
    }
  }
  // Torso: hips' midpoint to the neck scales the spine chain and the
  // vertical parts of the hip and clavicle offsets.
  {
    int count = 0;
    const double m = measure(
        [](const CanonicalTargets& f, Eigen::Vector3d* a, Eigen::Vector3d* b) {
          if (T(f, CJ::kLHip).weight <= 0 || T(f, CJ::kRHip).weight <= 0 ||
              T(f, CJ::kNeck).weight <= 0)
            return false;
          *a = 0.5 * (T(f, CJ::kLHip).p_world + T(f, CJ::kRHip).p_world);
          *b = T(f, CJ::kNeck).p_world;
          return true;
        },
        &count, 0.9);  // a bent spine only shortens the distance
    const double rest_m =
        (0.5 * (rest_p(CJ::kLHip) + rest_p(CJ::kRHip)) - rest_p(CJ::kNeck)).norm();
    const double ratio = record("hips-neck", rest_m, m, count);
    if (!std::isnan(ratio)) {
      for (int j = idx(CJ::kNeck); j > 0; j = skeleton.joint(j).parent) scale[j].setConstant(ratio);
      for (CJ side : {CJ::kLHip, CJ::kRHip, CJ::kLShoulder, CJ::kRShoulder}) {
        // hips: their own offset; shoulders: the clavicle's.
        int j = idx(side);
        if (side == CJ::kLShoulder || side == CJ::kRShoulder) j = skeleton.joint(j).parent;
        if (j > 0) scale[j].z() = ratio;
      }
    }
  }
  // Widths: hips and shoulders scale the sideways (x) parts of their offsets.
  auto width = [&](CJ l, CJ r, const std::string& name, bool through_clavicle) {
    int count = 0;
    const double m = measure(pair_of(l, r), &count, 0.9);  // shrugging only narrows
    const double ratio = record(name, (rest_p(l) - rest_p(r)).norm(), m, count);
    if (std::isnan(ratio)) return;
    for (CJ side : {l, r}) {
      int j = idx(side);
      scale[j].x() = ratio;
      if (through_clavicle) scale[skeleton.joint(j).parent].x() = ratio;
    }
  };
  width(CJ::kLHip, CJ::kRHip, "hip width", false);
  width(CJ::kLShoulder, CJ::kRShoulder, "shoulder width", true);
  // Everything unmeasured: the median ratio.
  double overall = 1.0;
  if (!ratios.empty()) {
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    overall = ratios[ratios.size() / 2];
  }
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    Eigen::Vector3d s = scale[j];
    for (int a = 0; a < 3; ++a) {
      if (std::isnan(s(a))) s(a) = overall;
    }
    if (j == 0) s.setConstant(overall);  // the root's height above the origin at rest
    out.SetOffset(j, skeleton.joint(j).offset_m.cwiseProduct(s));
  }
  if (report) *report = local;
  return out;
}

}  // namespace stagecap
