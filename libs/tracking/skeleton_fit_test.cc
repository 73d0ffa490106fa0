#include "tracking/skeleton_fit.h"
#include "core/random.h"

#include <random>

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

// A random pose inside the limits: every rotation DOF uniformly within the
// middle half of its range (root yaw anywhere), the root somewhere on a 4 m
// stage.
Eigen::VectorXd RandomPose(const Skeleton& sk, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::VectorXd q = sk.RestPose();
  for (int d = 0; d < sk.num_dofs(); ++d) {
    const Dof& dof = sk.dofs()[d];
    if (dof.type != DofType::kRotation) {
      q(d) = dof.type == DofType::kTz ? 0.1 * (u(rng) - 0.5) : 4 * (u(rng) - 0.5);
    } else if (dof.max - dof.min > 4 * M_PI) {
      q(d) = 2 * M_PI * (u(rng) - 0.5);  // root yaw
    } else {
      const double mid = 0.5 * (dof.min + dof.max), half = 0.25 * (dof.max - dof.min);
      q(d) = mid + half * (2 * u(rng) - 1);
    }
  }
  return q;
}

CanonicalTargets TargetsOf(const Skeleton& sk, const Eigen::VectorXd& q) {
  const SkeletonState s = sk.ForwardKinematics(q);
  CanonicalTargets t;
  for (int j = 0; j < kNumCanonicalJoints; ++j) {
    t[j].p_world = s.world_p[sk.CanonicalIndex(static_cast<CanonicalJoint>(j))];
    t[j].weight = 1;
  }
  return t;
}

TEST_CASE("skeleton fit recovers the joints of random poses from scratch") {
  const Skeleton& sk = Skeleton::Default();
  std::mt19937_64 rng(5);
  int good = 0;
  double worst = 0;
  const int trials = 40;
  for (int i = 0; i < trials; ++i) {
    const Eigen::VectorXd truth = RandomPose(sk, rng);
    const CanonicalTargets t = TargetsOf(sk, truth);
    const SkeletonFitResult r = FitSkeletonFromScratch(sk, t);
    CHECK(r.targets == kNumCanonicalJoints);
    worst = std::max(worst, r.rms_m);
    good += r.rms_m < 0.005;
  }
  INFO("worst rms " << worst << " m");
  // From the rest pose, LM reaches the exact joints in nearly every case (a
  // random pose can put an arm across the body, where a local method may
  // stop in a mirrored elbow).
  CHECK(good >= trials - 2);
}

TEST_CASE("skeleton fit with noisy, partial targets stays close and respects the limits") {
  const Skeleton& sk = Skeleton::Default();
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0, 0.01);
  const Eigen::VectorXd truth = RandomPose(sk, rng);
  CanonicalTargets t = TargetsOf(sk, truth);
  for (auto& target : t) target.p_world += DrawVector<3>(noise, rng);
  // Pose2Sim-like: no pelvis, spine, chest, head.
  for (CanonicalJoint j : {CanonicalJoint::kPelvis, CanonicalJoint::kSpine, CanonicalJoint::kChest,
                           CanonicalJoint::kHead})
    t[static_cast<int>(j)].weight = 0;
  const SkeletonFitResult r = FitSkeletonToTargets(sk, t, InitialPoseFromTargets(sk, t));
  CHECK(r.targets == kNumCanonicalJoints - 4);
  CHECK(r.rms_m < 0.02);  // ~ the noise, not a bad local minimum
  CHECK(r.dofs.isApprox(sk.ClampToLimits(r.dofs)));
  const SkeletonState s = sk.ForwardKinematics(r.dofs), st = sk.ForwardKinematics(truth);
  for (CanonicalJoint j : {CanonicalJoint::kLWrist, CanonicalJoint::kRAnkle, CanonicalJoint::kNeck})
    CHECK((s.world_p[sk.CanonicalIndex(j)] - st.world_p[sk.CanonicalIndex(j)]).norm() < 0.04);
}

TEST_CASE("no hips and no pelvis is an error, not a garbage pose") {
  CanonicalTargets t;
  t[static_cast<int>(CanonicalJoint::kLWrist)].weight = 1;
  CHECK_THROWS_AS(InitialPoseFromTargets(Skeleton::Default(), t), std::invalid_argument);
}

TEST_CASE("bone lengths follow the targets") {
  // A person with 8% longer legs, 5% shorter arms and wider shoulders.
  Skeleton person = Skeleton::Default();
  auto scale_chain = [&](CanonicalJoint lower, CanonicalJoint upper, double f) {
    for (int j = person.CanonicalIndex(lower); j != person.CanonicalIndex(upper);
         j = person.joint(j).parent)
      person.SetOffset(j, person.joint(j).offset_m * f);
  };
  for (auto [lo, up] : {std::pair{CanonicalJoint::kLKnee, CanonicalJoint::kLHip},
                        {CanonicalJoint::kRKnee, CanonicalJoint::kRHip},
                        {CanonicalJoint::kLAnkle, CanonicalJoint::kLKnee},
                        {CanonicalJoint::kRAnkle, CanonicalJoint::kRKnee}})
    scale_chain(lo, up, 1.08);
  for (auto [lo, up] : {std::pair{CanonicalJoint::kLElbow, CanonicalJoint::kLShoulder},
                        {CanonicalJoint::kRElbow, CanonicalJoint::kRShoulder},
                        {CanonicalJoint::kLWrist, CanonicalJoint::kLElbow},
                        {CanonicalJoint::kRWrist, CanonicalJoint::kRElbow}})
    scale_chain(lo, up, 0.95);
  for (CanonicalJoint sh : {CanonicalJoint::kLShoulder, CanonicalJoint::kRShoulder}) {
    const int j = person.CanonicalIndex(sh);
    Eigen::Vector3d o = person.joint(j).offset_m;
    o.x() *= 1.2;
    person.SetOffset(j, o);
    const int c = person.joint(j).parent;
    o = person.joint(c).offset_m;
    o.x() *= 1.2;
    person.SetOffset(c, o);
  }
  std::mt19937_64 rng(2);
  std::vector<CanonicalTargets> frames;
  for (int i = 0; i < 20; ++i) frames.push_back(TargetsOf(person, RandomPose(person, rng)));
  BoneLengthReport report;
  const Skeleton fitted = FitBoneLengthsToTargets(Skeleton::Default(), frames, 3, &report);
  CHECK(report.segments.size() == 9);
  const SkeletonState a = fitted.ForwardKinematics(fitted.RestPose()),
                      b = person.ForwardKinematics(person.RestPose());
  for (int j = 0; j < kNumCanonicalJoints; ++j) {
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      const auto cj = static_cast<CanonicalJoint>(j), ck = static_cast<CanonicalJoint>(k);
      if (cj == CanonicalJoint::kPelvis || ck == CanonicalJoint::kPelvis) continue;
      const double da =
          (a.world_p[fitted.CanonicalIndex(cj)] - a.world_p[fitted.CanonicalIndex(ck)]).norm();
      const double db =
          (b.world_p[person.CanonicalIndex(cj)] - b.world_p[person.CanonicalIndex(ck)]).norm();
      INFO(JointName(cj) << " - " << JointName(ck));
      CHECK(std::abs(da - db) < 0.004);
    }
  }
}

}  // namespace
}  // namespace stagecap
