#include "tracking/left_right.h"

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

// A model skeleton in the image (pixels): left joints at x = 300, right
// ones at x = 340, one row per joint.
std::array<Eigen::Vector2d, kNumCanonicalJoints> ModelUv() {
  std::array<Eigen::Vector2d, kNumCanonicalJoints> uv;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    const std::string_view n = kCanonicalJointNames[k];
    const double x = n.rfind("l_", 0) == 0 ? 300 : n.rfind("r_", 0) == 0 ? 340 : 320;
    uv[k] = {x, 100.0 + 15 * k};
  }
  return uv;
}

ViewDetections Exact(const std::array<Eigen::Vector2d, kNumCanonicalJoints>& uv) {
  ViewDetections d;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    d.uv[k] = uv[k] + Eigen::Vector2d(1.5, -1.0);  // a little noise
    d.confidence[k] = 0.9;
  }
  return d;
}

int Index(CanonicalJoint j) { return static_cast<int>(j); }

std::array<bool, kNumCanonicalJoints> AllValid() {
  std::array<bool, kNumCanonicalJoints> v;
  v.fill(true);
  return v;
}

TEST_CASE("left/right: a mirrored view is put back, an honest one left alone") {
  const auto uv = ModelUv();
  const LeftRightOptions o;
  ViewDetections honest = Exact(uv);
  const ViewDetections before = honest;
  CHECK(ResolveLeftRight(uv, AllValid(), o, &honest) == kNoSwap);
  CHECK(honest.uv == before.uv);
  // The whole body mirrored (the simulator's swaps, a detector seeing the back).
  ViewDetections mirrored = Exact(uv);
  for (auto [l, r] : {std::pair{CanonicalJoint::kLShoulder, CanonicalJoint::kRShoulder},
                      {CanonicalJoint::kLElbow, CanonicalJoint::kRElbow},
                      {CanonicalJoint::kLWrist, CanonicalJoint::kRWrist},
                      {CanonicalJoint::kLHip, CanonicalJoint::kRHip},
                      {CanonicalJoint::kLKnee, CanonicalJoint::kRKnee},
                      {CanonicalJoint::kLAnkle, CanonicalJoint::kRAnkle},
                      {CanonicalJoint::kLToe, CanonicalJoint::kRToe}})
    std::swap(mirrored.uv[Index(l)], mirrored.uv[Index(r)]);
  CHECK(ResolveLeftRight(uv, AllValid(), o, &mirrored) == kBodySwapped);
  CHECK(mirrored.uv == before.uv);
}

TEST_CASE(
    "left/right: with single chains, only the legs swapped are swapped back, a missing side moving "
    "along") {
  const auto uv = ModelUv();
  ViewDetections d = Exact(uv);
  const ViewDetections want = d;
  for (auto [l, r] : {std::pair{CanonicalJoint::kLHip, CanonicalJoint::kRHip},
                      {CanonicalJoint::kLKnee, CanonicalJoint::kRKnee},
                      {CanonicalJoint::kLAnkle, CanonicalJoint::kRAnkle},
                      {CanonicalJoint::kLToe, CanonicalJoint::kRToe}})
    std::swap(d.uv[Index(l)], d.uv[Index(r)]);
  // The detector missed the (swapped) left toe: its confidence travels with it.
  d.confidence[Index(CanonicalJoint::kLToe)] = 0;
  CHECK(ResolveLeftRight(uv, AllValid(), LeftRightOptions{}, &d) == kNoSwap);  // body only
  LeftRightOptions chains;
  chains.single_chains = true;
  CHECK(ResolveLeftRight(uv, AllValid(), chains, &d) == kLegsSwapped);
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    INFO(kCanonicalJointNames[k]);
    if (k == Index(CanonicalJoint::kRToe)) {
      CHECK(d.confidence[k] == 0);
    } else {
      CHECK(d.uv[k] == want.uv[k]);
    }
  }
}

TEST_CASE("left/right: an ambiguous view (sideways, both sides alike) is not flipped") {
  // Left and right project to the same column: swapping changes little.
  auto uv = ModelUv();
  for (int k = 0; k < kNumCanonicalJoints; ++k) uv[k].x() = 320 + (k % 2);
  ViewDetections d = Exact(uv);
  std::swap(d.uv[Index(CanonicalJoint::kLWrist)], d.uv[Index(CanonicalJoint::kRWrist)]);
  const ViewDetections before = d;
  CHECK(ResolveLeftRight(uv, AllValid(), LeftRightOptions{}, &d) == kNoSwap);
  CHECK(d.uv == before.uv);
  // Disabled: nothing is looked at.
  LeftRightOptions off;
  off.enabled = false;
  ViewDetections m = Exact(ModelUv());
  std::swap(m.uv[Index(CanonicalJoint::kLWrist)], m.uv[Index(CanonicalJoint::kRWrist)]);
  CHECK(ResolveLeftRight(ModelUv(), AllValid(), off, &m) == kNoSwap);
}

}  // namespace
}  // namespace stagecap
