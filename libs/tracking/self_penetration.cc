#include "tracking/self_penetration.h"

#include <array>
#include <map>
#include <string>

#include "core/options.h"

namespace stagecap {
namespace {

enum class Part { kOther, kTorso, kLLeg, kRLeg, kLUpperArm, kRUpperArm, kLForearm, kRForearm };

Part PartOfJoint(const Skeleton& skeleton, int joint) {
  static const std::map<std::string, std::array<Part, 3>> kByName = {
      // name without side: {no side, left, right}
      {"pelvis", {Part::kTorso, Part::kTorso, Part::kTorso}},
      {"spine", {Part::kTorso, Part::kTorso, Part::kTorso}},
      {"chest", {Part::kTorso, Part::kTorso, Part::kTorso}},
      {"neck", {Part::kOther, Part::kOther, Part::kOther}},
      {"head", {Part::kOther, Part::kOther, Part::kOther}},
      {"clavicle", {Part::kOther, Part::kOther, Part::kOther}},
      {"shoulder", {Part::kOther, Part::kLUpperArm, Part::kRUpperArm}},
      {"elbow", {Part::kOther, Part::kLForearm, Part::kRForearm}},
      {"wrist", {Part::kOther, Part::kLForearm, Part::kRForearm}},
      {"hand", {Part::kOther, Part::kLForearm, Part::kRForearm}},
      {"hip", {Part::kOther, Part::kLLeg, Part::kRLeg}},
      {"knee", {Part::kOther, Part::kLLeg, Part::kRLeg}},
      {"ankle", {Part::kOther, Part::kLLeg, Part::kRLeg}},
      {"toe", {Part::kOther, Part::kLLeg, Part::kRLeg}},
  };
  for (int j = joint; j >= 0; j = skeleton.joint(j).parent) {
    std::string name = skeleton.joint(j).name;
    int side = 0;
    if (name.rfind("l_", 0) == 0) side = 1;
    if (name.rfind("r_", 0) == 0) side = 2;
    if (side > 0) name = name.substr(2);
    const auto it = kByName.find(name);
    if (it != kByName.end()) return it->second[side];
  }
  return Part::kOther;
}

bool MustNotOverlap(Part a, Part b) {
  using P = Part;
  const auto is = [&](P x, P y) { return (a == x && b == y) || (a == y && b == x); };
  return is(P::kLLeg, P::kRLeg) || is(P::kLUpperArm, P::kRUpperArm) ||
         is(P::kLForearm, P::kRForearm) || is(P::kLUpperArm, P::kRForearm) ||
         is(P::kRUpperArm, P::kLForearm) || is(P::kLForearm, P::kTorso) ||
         is(P::kRForearm, P::kTorso);
}

}  // namespace

bool SelfPenetrationOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(weight, 0.0);
  STAGECAP_CHECK_OPTION_GT(radius_scale, 0.0);
  return true;
}

std::vector<std::pair<int, int>> SelfPenetrationPairs(const SogBody& sog,
                                                      const Skeleton& skeleton) {
  std::vector<Part> part(sog.size());
  for (int i = 0; i < sog.size(); ++i) part[i] = PartOfJoint(skeleton, sog.gaussians[i].joint);
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < sog.size(); ++i) {
    for (int j = i + 1; j < sog.size(); ++j) {
      if (MustNotOverlap(part[i], part[j])) pairs.emplace_back(i, j);
    }
  }
  return pairs;
}

double SelfPenetrationEnergy(const SogBody& sog, const Skeleton& skeleton,
                             const SkeletonState& state,
                             const std::vector<std::pair<int, int>>& pairs, double radius_scale,
                             Eigen::VectorXd* gradient) {
  if (gradient) gradient->setZero(skeleton.num_dofs());
  double energy = 0;
  Eigen::Matrix<double, 3, Eigen::Dynamic> J;
  const auto center = [&](int i) {
    const SogGaussian& g = sog.gaussians[i];
    return Eigen::Vector3d(state.world_p[g.joint] + state.world_R[g.joint] * g.offset_m);
  };
  for (const auto& [i, j] : pairs) {
    const Eigen::Vector3d ci = center(i), cj = center(j);
    const Eigen::Vector3d d = ci - cj;
    const double dist = d.norm();
    const double reach = radius_scale * (sog.gaussians[i].sigma_m + sog.gaussians[j].sigma_m);
    if (dist >= reach || dist < 1e-9) continue;
    const double depth = reach - dist;
    energy += depth * depth;
    if (gradient) {
      // dE/dc_i = -2 depth d / |d|, dE/dc_j = +2 depth d / |d|.
      const Eigen::Vector3d g_i = (-2 * depth / dist) * d;
      skeleton.PointJacobian(state, sog.gaussians[i].joint, ci, &J);
      gradient->noalias() += J.transpose() * g_i;
      skeleton.PointJacobian(state, sog.gaussians[j].joint, cj, &J);
      gradient->noalias() -= J.transpose() * g_i;
    }
  }
  return energy;
}

}  // namespace stagecap
