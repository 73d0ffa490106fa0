#include "body/retarget.h"

#include <random>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "support/shared_data.h"

namespace stagecap {
namespace {

double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i] / n;
    mb += b[i] / n;
  }
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

struct RetargetQuality {
  double min_wrist_corr_abs = 1;    // wrists, world trajectories (x, y, z)
  double min_joint_corr_abs = 1;    // wrists, ankles, head
  double min_wrist_corr_local = 1;  // wrists relative to the pelvis
  double median_bone_angle_deg = 0, p99_bone_angle_deg = 0;
};

// Compares our FK with the clip's own joints (mapped to our frame, scaled).
RetargetQuality Measure(const BvhClip& clip, const Skeleton& s, const RetargetResult& r) {
  const Eigen::Matrix3d M = DefaultWorldFromBvh();
  RetargetQuality q;
  std::vector<double> angles;
  for (const char* wrist : {"l_wrist", "r_wrist", "l_ankle", "r_ankle", "head"}) {
    const int j = s.JointIndex(wrist);
    const int pelvis = 0;
    std::array<std::vector<double>, 3> ours_abs, theirs_abs, ours_loc, theirs_loc;
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::Vector3d> p;
    for (int f = 0; f < clip.num_frames(); f += 2) {
      const SkeletonState st = s.ForwardKinematics(r.poses[f]);
      clip.ForwardKinematics(f, &R, &p);
      const Eigen::Vector3d theirs = r.translation_scale * (M * p[r.bvh_joint[j]]);
      const Eigen::Vector3d theirs_root = r.translation_scale * (M * p[r.bvh_joint[pelvis]]);
      for (int k = 0; k < 3; ++k) {
        ours_abs[k].push_back(st.world_p[j](k));
        theirs_abs[k].push_back(theirs(k));
        ours_loc[k].push_back(st.world_p[j](k) - st.world_p[pelvis](k));
        theirs_loc[k].push_back(theirs(k) - theirs_root(k));
      }
    }
    for (int k = 0; k < 3; ++k) {
      UNSCOPED_INFO(wrist << " axis " << k << ": abs " << Correlation(ours_abs[k], theirs_abs[k])
                          << " local " << Correlation(ours_loc[k], theirs_loc[k]));
      const bool is_wrist = std::string(wrist).find("wrist") != std::string::npos;
      q.min_joint_corr_abs =
          std::min(q.min_joint_corr_abs, Correlation(ours_abs[k], theirs_abs[k]));
      if (!is_wrist) continue;
      q.min_wrist_corr_abs =
          std::min(q.min_wrist_corr_abs, Correlation(ours_abs[k], theirs_abs[k]));
      q.min_wrist_corr_local =
          std::min(q.min_wrist_corr_local, Correlation(ours_loc[k], theirs_loc[k]));
    }
  }
  // Bone directions of the limbs: ours vs the clip's (a flipped limb is ~180 deg off).
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  for (int f = 0; f < clip.num_frames(); f += 2) {
    const SkeletonState st = s.ForwardKinematics(r.poses[f]);
    clip.ForwardKinematics(f, &R, &p);
    for (const char* child :
         {"l_elbow", "l_wrist", "r_elbow", "r_wrist", "l_knee", "l_ankle", "r_knee", "r_ankle"}) {
      const int c = s.JointIndex(child);
      const int j = s.joint(c).parent;
      const Eigen::Vector3d ours = (st.world_p[c] - st.world_p[j]).normalized();
      const Eigen::Vector3d theirs = (M * (p[r.bvh_joint[c]] - p[r.bvh_joint[j]])).normalized();
      angles.push_back(std::acos(std::clamp(ours.dot(theirs), -1.0, 1.0)) * 180 / M_PI);
    }
  }
  std::sort(angles.begin(), angles.end());
  q.median_bone_angle_deg = angles[angles.size() / 2];
  q.p99_bone_angle_deg = angles[angles.size() * 99 / 100];
  return q;
}

std::filesystem::path FindClip(const std::string& name) {
  const std::filesystem::path debian = "/usr/share/assimp/models/BVH/" + name;
  if (std::filesystem::exists(debian)) return debian;
  return STAGECAP_REQUIRE_SHARED_DATA("motion/cmu/" + name);
}

void CheckClip(const std::filesystem::path& path, const std::string& expected_map) {
  const BvhClip clip = ReadBvh(path);
  std::string map_name;
  const JointMap map = DetectJointMap(clip, &map_name);
  CHECK(map_name == expected_map);
  SECTION("onto the default actor (its own proportions)") {
    const Skeleton& s = Skeleton::Default();
    const RetargetResult r = Retarget(clip, s, map);
    REQUIRE(r.poses.size() == static_cast<size_t>(clip.num_frames()));
    CHECK(r.translation_scale == Approx(0.056).margin(0.01));  // CMU units are ~0.056 m
    const RetargetQuality q = Measure(clip, s, r);
    INFO("wrist corr abs " << q.min_wrist_corr_abs << " joints " << q.min_joint_corr_abs
                           << " wrist local " << q.min_wrist_corr_local << " bone angle median "
                           << q.median_bone_angle_deg << " p99 " << q.p99_bone_angle_deg);
    CHECK(q.min_wrist_corr_abs > 0.95);  // different proportions: see the next section
    CHECK(q.min_joint_corr_abs > 0.95);
    CHECK(q.median_bone_angle_deg < 1.0);  // limbs point where the clip's point: no flips
    CHECK(q.p99_bone_angle_deg < 12.0);
    double min_ankle = 1e9;
    for (const auto& pose : r.poses) {
      min_ankle =
          std::min(min_ankle, s.ForwardKinematics(pose).world_p[s.JointIndex("l_ankle")].z());
    }
    CHECK(min_ankle > -0.05);  // feet stay near the floor
    CHECK(min_ankle < 0.25);
  }
  SECTION("onto an actor with the clip's bone lengths") {
    Skeleton s = Skeleton::Default();
    FitBoneLengthsToClip(clip, map, 0.056, &s);
    const RetargetResult r = Retarget(clip, s, map);
    CHECK(r.translation_scale == Approx(0.056).epsilon(1e-9));
    const RetargetQuality q = Measure(clip, s, r);
    INFO("wrist corr abs " << q.min_wrist_corr_abs << " joints " << q.min_joint_corr_abs
                           << " wrist local " << q.min_wrist_corr_local << " bone angle median "
                           << q.median_bone_angle_deg << " p99 " << q.p99_bone_angle_deg);
    CHECK(q.min_wrist_corr_abs > 0.99);
    CHECK(q.min_joint_corr_abs > 0.95);
    CHECK(q.min_wrist_corr_local > 0.97);
    CHECK(q.median_bone_angle_deg < 1.0);
    CHECK(q.p99_bone_angle_deg < 12.0);
  }
}

// A walking-like clip in two layouts: CMU's (the root is Hips at OFFSET 0
// with absolute position channels) and the game-industry one (a root joint on
// the floor, Hips below it with the standing hip height as OFFSET and
// absolute position channels). Units: cm, y up.
std::string TwoLayoutClip(bool floor_rooted) {
  const char* body = R"(
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    JOINT LeftUpLeg
    {
      OFFSET 9 -5 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftLeg
      {
        OFFSET 0 -44 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT LeftFoot
        {
          OFFSET 0 -42 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 0 -4 12
          }
        }
      }
    }
    JOINT RightUpLeg
    {
      OFFSET -9 -5 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT RightLeg
      {
        OFFSET 0 -44 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT RightFoot
        {
          OFFSET 0 -42 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 0 -4 12
          }
        }
      }
    }
    JOINT Spine
    {
      OFFSET 0 12 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Neck
      {
        OFFSET 0 40 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT Head
        {
          OFFSET 0 10 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 0 18 0
          }
        }
      }
    }
  }
)";
  std::string text = "HIERARCHY\n";
  if (floor_rooted) {
    text += "ROOT Root\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation "
            "Xrotation Yrotation\n  JOINT Hips\n  {\n    OFFSET 0 96 0";
  } else {
    text += "ROOT Hips\n{\n  OFFSET 0 0 0";
  }
  text += body;
  if (floor_rooted) text += "}\n";
  const int frames = 20;
  text += fmt::format("MOTION\nFrames: {}\nFrame Time: 0.0333333\n", frames);
  for (int f = 0; f < frames; ++f) {
    const double a = 25.0 * std::sin(0.3 * f);  // hip swing, degrees
    std::string row;
    if (floor_rooted) row += "0 0 0 0 0 0 ";
    row += fmt::format("{} {} {} 0 0 {} ", 0.5 * f, 96 + 1.5 * std::cos(0.6 * f), 4.0 * f, 2.0 * f);
    row += fmt::format("0 {} 0 0 {} 0 0 0 0 ", a, std::max(0.0, -a));   // left leg
    row += fmt::format("0 {} 0 0 {} 0 0 0 0 ", -a, std::max(0.0, a));   // right leg
    row += "0 3 0 0 0 0 0 -3 0\n";                                      // spine, neck, head
    text += row;
  }
  return text;
}

TEST_CASE("floor-rooted clips (Hips below a floor-level root) stand on the floor like CMU's") {
  const BvhClip cmu = ParseBvh(TwoLayoutClip(false), "cmu_layout.bvh");
  const BvhClip floor = ParseBvh(TwoLayoutClip(true), "floor_rooted.bvh");
  const Skeleton& s = Skeleton::Default();
  const RetargetResult a = Retarget(cmu, s, BuiltinJointMap("cmu"));
  const RetargetResult b = Retarget(floor, s, BuiltinJointMap("cmu"));
  REQUIRE(a.poses.size() == 20);
  REQUIRE(b.poses.size() == 20);
  CHECK(b.translation_scale == Approx(a.translation_scale).epsilon(1e-9));
  const int la = s.JointIndex("l_ankle"), ra = s.JointIndex("r_ankle");
  double worst_difference_m = 0, worst_floor_m = 0;
  for (size_t f = 0; f < a.poses.size(); ++f) {
    const SkeletonState sa = s.ForwardKinematics(a.poses[f]);
    const SkeletonState sb = s.ForwardKinematics(b.poses[f]);
    for (int j = 0; j < s.num_joints(); ++j) {
      worst_difference_m = std::max(worst_difference_m, (sa.world_p[j] - sb.world_p[j]).norm());
    }
    // The legs are straight whenever the swing is zero, so the lower ankle
    // is the one on the floor: within the actor's ankle height.
    worst_floor_m = std::max(worst_floor_m, std::min(sb.world_p[la].z(), sb.world_p[ra].z()));
  }
  CHECK(worst_difference_m < 1e-6);  // the two layouts are the same motion
  const SkeletonState rest_b = s.ForwardKinematics(b.poses[0]);
  INFO("ankles at frame 0: " << rest_b.world_p[la].z() << " " << rest_b.world_p[ra].z());
  CHECK(std::abs(rest_b.world_p[la].z()) < 0.15);  // the issue's bound: within 15 cm of z = 0
  CHECK(std::abs(rest_b.world_p[ra].z()) < 0.15);
  CHECK(worst_floor_m < 0.15);
  // Adding the channels to the OFFSET (the old reading) put the hips at twice
  // their height: the clip's FK shows where its Hips are.
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  floor.ForwardKinematics(0, &R, &p);
  CHECK(p[floor.JointIndex("Hips")].y() == Approx(97.5));
  floor.ForwardKinematics(-1, &R, &p);  // rest: the OFFSET
  CHECK(p[floor.JointIndex("Hips")].y() == Approx(96));
}

TEST_CASE("CMU 01_01 (CMU names) retargets without limb flips") {
  const auto path = FindClip("01_01.bvh");
  if (!path.empty()) CheckClip(path, "cmu");
}

TEST_CASE("CMU 131_01 (3dsMax names, arms-down rest, ZXY channels) retargets without limb flips") {
  const auto path = STAGECAP_REQUIRE_SHARED_DATA("motion/cmu/131_01.bvh");
  if (!path.empty()) CheckClip(path, "3dsmax");
}

TEST_CASE("BVH export -> import reproduces joint positions within 1e-4 m") {
  const Skeleton& s = Skeleton::Default();
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n(0, 0.05);
  std::vector<Eigen::VectorXd> poses;
  Eigen::VectorXd q = s.RestPose();
  for (int f = 0; f < 60; ++f) {  // a smooth random walk within the limits
    for (int d = 0; d < s.num_dofs(); ++d) q(d) += n(rng);
    q = s.ClampToLimits(q);
    poses.push_back(q);
  }
  const BvhClip exported =
      ParseBvh(FormatBvh(SkeletonMotionToBvh(s, poses, 1.0 / 30)), "export.bvh");
  CHECK(exported.num_frames() == 60);
  CHECK(exported.frame_time_s == Approx(1.0 / 30));
  // The file's own FK, in metres and our frame.
  const Eigen::Matrix3d M = DefaultWorldFromBvh();
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  double worst_file = 0, worst_retarget = 0;
  RetargetOptions options;
  options.translation_scale = 0.01;  // centimetres
  const RetargetResult back = Retarget(exported, s, StagecapJointMap(s), options);
  for (int f = 0; f < 60; ++f) {
    exported.ForwardKinematics(f, &R, &p);
    const SkeletonState ours = s.ForwardKinematics(poses[f]);
    const SkeletonState again = s.ForwardKinematics(back.poses[f]);
    for (int j = 0; j < s.num_joints(); ++j) {
      worst_file = std::max(worst_file, (0.01 * (M * p[j]) - ours.world_p[j]).norm());
      worst_retarget = std::max(worst_retarget, (again.world_p[j] - ours.world_p[j]).norm());
    }
  }
  INFO("file FK " << worst_file << " m, re-imported " << worst_retarget << " m");
  CHECK(worst_file < 1e-4);
  CHECK(worst_retarget < 1e-4);
}

TEST_CASE("joint maps: YAML, unknown joints, unmapped root") {
  const JointMap m =
      ParseJointMapYaml("pelvis: Hips\nl_hand: [LFingers, LeftHand_end]\n", "map.yaml");
  REQUIRE(m.entries.size() == 2);
  CHECK(m.entries[1].second == std::vector<std::string>{"LFingers", "LeftHand_end"});
  const BvhClip clip = ParseBvh(
      "HIERARCHY\nROOT Root\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n",
      "root.bvh");
  CHECK_THROWS_WITH(ResolveJointMap(m, Skeleton::Default(), clip),
                    Catch::Contains("root 'pelvis'"));
  CHECK_THROWS_WITH(
      ResolveJointMap(ParseJointMapYaml("tail: Hips\n", "x"), Skeleton::Default(), clip),
      Catch::Contains("'tail'"));
  CHECK_THROWS_WITH(ReadJointMap("/nonexistent.yaml"), Catch::Contains("/nonexistent.yaml"));
}

}  // namespace
}  // namespace stagecap
