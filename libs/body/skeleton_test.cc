#include "body/skeleton.h"
#include "core/random.h"

#include <random>

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

Eigen::VectorXd RandomPose(const Skeleton& s, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::VectorXd q(s.num_dofs());
  for (int d = 0; d < s.num_dofs(); ++d) {
    const Dof& dof = s.dofs()[d];
    if (dof.type != DofType::kRotation) {
      q(d) = 2 * u(rng) - 1;
    } else {
      const double lo = std::max(dof.min, -M_PI), hi = std::min(dof.max, M_PI);
      q(d) = lo + (hi - lo) * u(rng);
    }
  }
  return q;
}

TEST_CASE("default skeleton has the canonical joints and about 40 DOFs") {
  const Skeleton& s = Skeleton::Default();
  CHECK(s.num_joints() == 26);
  CHECK(s.num_dofs() == 49);
  for (int c = 0; c < kNumCanonicalJoints; ++c) {
    const int j = s.CanonicalIndex(static_cast<CanonicalJoint>(c));
    REQUIRE(j >= 0);
    CHECK(s.joint(j).name == kCanonicalJointNames[c]);
  }
  // Hinges where anatomy has them.
  CHECK(s.joint(s.JointIndex("l_elbow")).dofs.size() == 1);
  CHECK(s.joint(s.JointIndex("r_knee")).dofs.size() == 1);
  // Limits are read in degrees.
  const Dof& knee = s.dofs()[s.joint(s.JointIndex("l_knee")).dofs[0]];
  CHECK(knee.max == Approx(155 * M_PI / 180));
  CHECK(knee.min == Approx(-5 * M_PI / 180));
}

TEST_CASE("rest pose and anatomical directions") {
  const Skeleton& s = Skeleton::Default();
  const SkeletonState rest = s.ForwardKinematics(s.RestPose());
  const auto p = [&](const char* n) { return rest.world_p[s.JointIndex(n)]; };
  CHECK(p("head_top").z() == Approx(1.77).margin(0.03));  // a ~1.75 m actor
  CHECK(p("l_wrist").x() < -0.6);                         // actor's left is -x, T-pose
  CHECK(p("r_wrist").x() > 0.6);
  CHECK(p("l_toe").y() > p("l_ankle").y());  // faces +y
  // Flexing the knee (positive) moves the ankle backwards; the elbow forwards.
  Eigen::VectorXd q = s.RestPose();
  q(s.joint(s.JointIndex("l_knee")).dofs[0]) = M_PI / 2;
  q(s.joint(s.JointIndex("r_elbow")).dofs[0]) = M_PI / 2;
  q(s.joint(s.JointIndex("l_elbow")).dofs[0]) = M_PI / 2;
  q(s.joint(s.JointIndex("l_hip")).dofs[0]) = 0.5;  // hip flexion lifts the knee forwards
  const SkeletonState bent = s.ForwardKinematics(q);
  const auto b = [&](const char* n) { return bent.world_p[s.JointIndex(n)]; };
  CHECK(b("l_ankle").y() < b("l_knee").y() - 0.3);
  CHECK(b("l_knee").y() > 0.1);
  CHECK(b("r_wrist").y() > 0.2);
  CHECK(b("l_wrist").y() > 0.2);
  // Bone lengths are preserved by any pose.
  std::mt19937_64 rng(5);
  const SkeletonState any = s.ForwardKinematics(RandomPose(s, rng));
  for (int j = 1; j < s.num_joints(); ++j) {
    const int parent = s.joint(j).parent;
    CHECK((any.world_p[j] - any.world_p[parent]).norm() == Approx(s.joint(j).offset_m.norm()));
  }
}

TEST_CASE("point Jacobians equal central differences to 1e-6 relative") {
  const Skeleton& s = Skeleton::Default();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = RandomPose(s, rng);
    const SkeletonState state = s.ForwardKinematics(q);
    for (int j = 0; j < s.num_joints(); ++j) {
      // The joint centre and a point rigidly attached to the joint.
      const Eigen::Vector3d local = DrawVector<3>(u, rng);
      for (const Eigen::Vector3d& q_local : {Eigen::Vector3d::Zero().eval(), local}) {
        const Eigen::Vector3d p = state.world_p[j] + state.world_R[j] * q_local;
        Eigen::Matrix<double, 3, Eigen::Dynamic> J;
        s.PointJacobian(state, j, p, &J);
        Eigen::Matrix<double, 3, Eigen::Dynamic> J_fd(3, s.num_dofs());
        const double h = 1e-6;
        for (int d = 0; d < s.num_dofs(); ++d) {
          Eigen::VectorXd qp = q, qm = q;
          qp(d) += h;
          qm(d) -= h;
          const SkeletonState sp = s.ForwardKinematics(qp), sm = s.ForwardKinematics(qm);
          J_fd.col(d) = ((sp.world_p[j] + sp.world_R[j] * q_local) -
                         (sm.world_p[j] + sm.world_R[j] * q_local)) /
                        (2 * h);
        }
        worst = std::max(worst, (J - J_fd).norm() / std::max(J.norm(), 1e-12));
        // Only the chain's DOFs move the point.
        for (int d = 0; d < s.num_dofs(); ++d) {
          if (!s.IsAncestor(s.dofs()[d].joint, j)) CHECK(J.col(d).norm() == 0.0);
        }
      }
    }
  }
  INFO("worst relative error " << worst);
  CHECK(worst < 1e-6);
}

TEST_CASE("limits clamp and YAML round trips") {
  const Skeleton& s = Skeleton::Default();
  Eigen::VectorXd q = Eigen::VectorXd::Constant(s.num_dofs(), 10.0);
  const Eigen::VectorXd c = s.ClampToLimits(q);
  for (int d = 0; d < s.num_dofs(); ++d) CHECK(c(d) <= s.dofs()[d].max);
  const Skeleton again = Skeleton::FromYaml(s.ToYaml(), "again");
  REQUIRE(again.num_dofs() == s.num_dofs());
  for (int d = 0; d < s.num_dofs(); ++d) {
    CHECK(again.dofs()[d].axis == s.dofs()[d].axis);
    CHECK(again.dofs()[d].max == Approx(s.dofs()[d].max));
  }
  std::mt19937_64 rng(2);
  const Eigen::VectorXd pose = RandomPose(s, rng);
  CHECK((again.ForwardKinematics(pose).world_p.back() - s.ForwardKinematics(pose).world_p.back())
            .norm() < 1e-12);
}

TEST_CASE("bad skeleton files name the joint and field") {
  auto error = [](const std::string& yaml) {
    try {
      Skeleton::FromYaml(yaml, "sk.yaml");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(error("joints:\n  - name: pelvis\n    dofs: [[rw, 0, 1]]\n"),
             Catch::Contains("sk.yaml") && Catch::Contains("pelvis") && Catch::Contains("rw"));
  CHECK_THAT(error("joints:\n  - name: pelvis\n  - name: spine\n    parent: chest\n"),
             Catch::Contains("unknown parent 'chest'"));
  CHECK_THAT(error("joints:\n  - name: pelvis\n    ofset: [0, 0, 1]\n"), Catch::Contains("ofset"));
  CHECK_THAT(error("joints:\n  - name: pelvis\n"), Catch::Contains("canonical joint 'spine'"));
  CHECK_THAT(error("joints: [\n"), Catch::Contains("sk.yaml: line"));
}

}  // namespace
}  // namespace stagecap
