#include "tracking/self_penetration.h"

#include <catch2/catch.hpp>

#include "body/actor.h"

namespace stagecap {
namespace {

const Actor& TestActor() {
  static const Actor actor = BuildDefaultActor();
  return actor;
}

// Arms hanging at the sides, legs straight: a pose nothing penetrates in.
Eigen::VectorXd Standing(const Skeleton& sk) {
  Eigen::VectorXd q = sk.RestPose();
  q(sk.joint(sk.JointIndex("l_shoulder")).dofs[0]) -= 1.2;
  q(sk.joint(sk.JointIndex("r_shoulder")).dofs[0]) += 1.2;
  return sk.ClampToLimits(q);
}

}  // namespace

TEST_CASE("self-penetration: pairs are between sibling limbs and forearms vs the torso") {
  const Actor& actor = TestActor();
  const auto pairs = SelfPenetrationPairs(actor.sog, actor.skeleton);
  REQUIRE(!pairs.empty());
  const Skeleton& sk = actor.skeleton;
  const int l_knee = sk.JointIndex("l_knee"), r_knee = sk.JointIndex("r_knee");
  const int chest = sk.JointIndex("chest"), l_elbow = sk.JointIndex("l_elbow");
  bool knees = false, forearm_chest = false;
  for (const auto& [i, j] : pairs) {
    const int a = actor.sog.gaussians[i].joint, b = actor.sog.gaussians[j].joint;
    knees |= (a == l_knee && b == r_knee) || (a == r_knee && b == l_knee);
    forearm_chest |= (a == l_elbow && b == chest) || (a == chest && b == l_elbow);
    // Never a limb against itself, never the head.
    CHECK(a != b);
    CHECK(sk.joint(a).name != "head");
    CHECK(sk.joint(b).name != "head");
  }
  CHECK(knees);
  CHECK(forearm_chest);
}

TEST_CASE(
    "self-penetration: zero when standing, positive with a leg in the other, exact gradient") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto pairs = SelfPenetrationPairs(actor.sog, sk);
  const SelfPenetrationOptions o;
  const auto energy = [&](const Eigen::VectorXd& q, Eigen::VectorXd* g = nullptr) {
    return SelfPenetrationEnergy(actor.sog, sk, sk.ForwardKinematics(q), pairs, o.radius_scale, g);
  };
  const Eigen::VectorXd standing = Standing(sk);
  CHECK(energy(standing) == 0.0);
  // The left leg swung across into the right one: of the left hip's DOFs
  // at either limit, the pose that penetrates most (adduction).
  Eigen::VectorXd crossed = standing;
  for (int d : sk.joint(sk.JointIndex("l_hip")).dofs) {
    for (double v : {sk.dofs()[d].min, sk.dofs()[d].max}) {
      Eigen::VectorXd q = standing;
      q(d) = v;
      if (energy(q) > energy(crossed)) crossed = q;
    }
  }
  const double e = energy(crossed);
  REQUIRE(e > 1e-4);
  Eigen::VectorXd g;
  energy(crossed, &g);
  Eigen::VectorXd numeric(sk.num_dofs());
  for (int d = 0; d < sk.num_dofs(); ++d) {
    Eigen::VectorXd a = crossed, b = crossed;
    a(d) += 1e-6;
    b(d) -= 1e-6;
    numeric(d) = (energy(a) - energy(b)) / 2e-6;
  }
  CHECK((g - numeric).norm() <= 1e-5 * std::max(1.0, numeric.norm()));
  // A step down the gradient separates the legs.
  CHECK(energy(crossed - 0.05 * g / g.norm()) < e);
}

}  // namespace stagecap
