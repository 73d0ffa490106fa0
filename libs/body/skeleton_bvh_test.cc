#include "body/skeleton_bvh.h"

#include <random>

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

Eigen::VectorXd RandomPose(const Skeleton& sk, std::mt19937& rng) {
  Eigen::VectorXd d = sk.RestPose();
  for (int i = 0; i < sk.num_dofs(); ++i) {
    // Root translations may be unbounded: sample them within a studio.
    std::uniform_real_distribution<double> u(std::max(sk.dofs()[i].min, -2.0),
                                             std::min(sk.dofs()[i].max, 2.0));
    d(i) = u(rng);
  }
  return d;
}

TEST_CASE("BVH export reproduces the skeleton's joint positions", "[bvh]") {
  const Skeleton& sk = Skeleton::Default();
  std::mt19937 rng(3);
  std::vector<Eigen::VectorXd> poses;
  std::vector<MotionFrame> frames;
  for (int f = 0; f < 5; ++f) {
    poses.push_back(RandomPose(sk, rng));
    frames.push_back(MotionFrameFromDofs(sk, poses.back()));
  }
  for (bool y_up : {true, false}) {
    BvhExportOptions o;
    o.y_up = y_up;
    // Through text: what a reader of the file gets.
    const BvhClip clip =
        ParseBvh(FormatBvh(MotionToBvh(HierarchyFromSkeleton(sk), frames, 1.0 / 30, o)), "mem");
    REQUIRE(clip.num_frames() == 5);
    REQUIRE(clip.frame_time_s == Approx(1.0 / 30).epsilon(1e-6));
    Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
    if (y_up) A << 1, 0, 0, 0, 0, 1, 0, -1, 0;
    for (int f = 0; f < 5; ++f) {
      const SkeletonState s = sk.ForwardKinematics(poses[f]);
      std::vector<Eigen::Matrix3d> R;
      std::vector<Eigen::Vector3d> p;
      clip.ForwardKinematics(f, &R, &p);
      for (int j = 0; j < sk.num_joints(); ++j) {
        const int b = clip.JointIndex(sk.joint(j).name);
        REQUIRE(b >= 0);
        const Eigen::Vector3d p_world = A.transpose() * p[b] / 100.0;
        INFO("frame " << f << " joint " << sk.joint(j).name);
        CHECK((p_world - s.world_p[j]).norm() < 1e-5);  // file precision: 1e-6 cm, degrees
      }
    }
  }
}

TEST_CASE("BVH export: every leaf has an End Site and bad hierarchies are rejected", "[bvh]") {
  const Skeleton& sk = Skeleton::Default();
  MotionHierarchy h = HierarchyFromSkeleton(sk);
  const BvhClip clip = MotionToBvh(h, {MotionFrameFromDofs(sk, sk.RestPose())}, 0.04);
  int leaves = 0;
  for (int j = 0; j < sk.num_joints(); ++j) leaves += sk.Children(j).empty();
  int ends = 0;
  for (const BvhJoint& j : clip.joints) ends += j.end_site;
  CHECK(ends == leaves);
  CHECK(clip.num_channels == 6 + 3 * (sk.num_joints() - 1));

  MotionHierarchy bad = h;
  bad.parents[1] = 5;
  CHECK_THROWS_AS(MotionToBvh(bad, {}, 0.04), std::invalid_argument);
  MotionFrame short_frame;
  short_frame.local_rotations.resize(2, Eigen::Quaterniond::Identity());
  CHECK_THROWS_AS(MotionToBvh(h, {short_frame}, 0.04), std::invalid_argument);
}

}  // namespace
}  // namespace stagecap
