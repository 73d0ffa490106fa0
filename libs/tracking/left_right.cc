#include "tracking/left_right.h"

#include <algorithm>
#include <utility>

#include "core/options.h"

namespace stagecap {
namespace {

using J = CanonicalJoint;
constexpr std::pair<J, J> kArmPairs[] = {
    {J::kLShoulder, J::kRShoulder}, {J::kLElbow, J::kRElbow}, {J::kLWrist, J::kRWrist}};
constexpr std::pair<J, J> kLegPairs[] = {
    {J::kLHip, J::kRHip}, {J::kLKnee, J::kRKnee}, {J::kLAnkle, J::kRAnkle}, {J::kLToe, J::kRToe}};

int Index(J j) { return static_cast<int>(j); }

}  // namespace

bool LeftRightOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(cap_px, 0.0);
  STAGECAP_CHECK_OPTION_GE(margin, 0.0);
  STAGECAP_CHECK_OPTION_LT(margin, 1.0);
  STAGECAP_CHECK_OPTION_GE(min_pairs, 1);
  return true;
}

LeftRightSwap ResolveLeftRight(const std::array<Eigen::Vector2d, kNumCanonicalJoints>& model_uv,
                               const std::array<bool, kNumCanonicalJoints>& model_valid,
                               const LeftRightOptions& o, ViewDetections* d) {
  if (!o.enabled) return kNoSwap;
  const double cap2 = o.cap_px * o.cap_px;
  // The cost of detection `from` standing for model joint `to`.
  auto cost = [&](int from, int to) {
    const double c = d->confidence[from];
    if (c <= 0 || !model_valid[to]) return 0.0;
    return c * std::min(cap2, (d->uv[from] - model_uv[to]).squaredNorm());
  };
  // Per chain its cost as given and swapped (the chains are independent),
  // over the pairs detected on both sides and in the model: a lone
  // detection says nothing about which side it is (its side's model joint
  // may be the one that drifted).
  auto chain = [&](const auto& pairs, double* given, double* swapped) {
    *given = *swapped = 0;
    int both = 0;
    for (const auto& [l, r] : pairs) {
      const int a = Index(l), b = Index(r);
      if (!(d->confidence[a] > 0 && d->confidence[b] > 0 && model_valid[a] && model_valid[b]))
        continue;
      *given += cost(a, a) + cost(b, b);
      *swapped += cost(a, b) + cost(b, a);
      ++both;
    }
    return both;
  };
  double arms_given = 0, arms_swapped = 0, legs_given = 0, legs_swapped = 0;
  const int arm_pairs = chain(kArmPairs, &arms_given, &arms_swapped);
  const int leg_pairs = chain(kLegPairs, &legs_given, &legs_swapped);
  // Too few pairs seen on both sides to tell a mirrored view (o.min_pairs).
  if (arm_pairs + leg_pairs < o.min_pairs) return kNoSwap;
  const double given = arms_given + legs_given;
  double best = given;
  int choice = kNoSwap;
  const double costs[4] = {given, arms_swapped + legs_given, arms_given + legs_swapped,
                           arms_swapped + legs_swapped};
  for (int k = 1; k < 4; ++k) {
    if (k != kBodySwapped && !o.single_chains) continue;
    if ((k & kArmsSwapped) && arm_pairs == 0) continue;
    if ((k & kLegsSwapped) && leg_pairs == 0) continue;
    if (costs[k] < best) {
      best = costs[k];
      choice = k;
    }
  }
  if (choice == kNoSwap || !(best < (1.0 - o.margin) * given)) return kNoSwap;
  auto swap_pairs = [&](const auto& pairs) {
    for (const auto& [l, r] : pairs) {
      std::swap(d->uv[Index(l)], d->uv[Index(r)]);
      std::swap(d->confidence[Index(l)], d->confidence[Index(r)]);
    }
  };
  if (choice & kArmsSwapped) swap_pairs(kArmPairs);
  if (choice & kLegsSwapped) swap_pairs(kLegPairs);
  return static_cast<LeftRightSwap>(choice);
}

}  // namespace stagecap
