#include "body/retarget.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "core/options.h"

namespace stagecap {
namespace {

using Candidates = std::vector<std::string>;

// Minimal rotation taking unit vector a onto unit vector b.
Eigen::Matrix3d MinimalRotation(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

// Rotation best mapping directions `from` onto `to` (Kabsch, unit weights).
Eigen::Matrix3d Kabsch(const std::vector<Eigen::Vector3d>& from,
                       const std::vector<Eigen::Vector3d>& to) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) H += from[i] * to[i].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() > 0 ? 1.0 : -1.0;
  return svd.matrixV() * D * svd.matrixU().transpose();
}

// World rotation of a joint given the directions of its mapped child bones:
// full alignment with >= 2 non-parallel children, else swing-correct `guess`.
Eigen::Matrix3d AlignChildren(const Eigen::Matrix3d& guess,
                              const std::vector<Eigen::Vector3d>& ours,
                              const std::vector<Eigen::Vector3d>& theirs) {
  if (ours.empty()) return guess;
  if (ours.size() >= 2) {
    const Eigen::Vector3d n = ours[0].cross(ours[1]);
    bool spread = n.norm() > 0.2;
    for (size_t i = 2; !spread && i < ours.size(); ++i)
      spread = ours[0].cross(ours[i]).norm() > 0.2;
    if (spread) return Kabsch(ours, theirs);
  }
  return MinimalRotation(guess * ours[0], theirs[0]) * guess;
}

struct ChildBones {
  std::vector<int> ours;  // our child joints that are mapped
};

}  // namespace

Eigen::Matrix3d DefaultWorldFromBvh() {
  Eigen::Matrix3d M;
  M << -1, 0, 0,  // world x (actor's right) = -bvh x (bvh x = actor's left)
      0, 0, 1,    // world y (forward) = bvh z
      0, 1, 0;    // world z (up) = bvh y
  return M;
}

JointMap BuiltinJointMap(const std::string& name) {
  JointMap m;
  if (name == "cmu") {
    m.entries = {{"pelvis", {"Hips"}},
                 {"spine", {"Spine", "LowerBack"}},
                 {"chest", {"Spine1"}},
                 {"neck", {"Neck1", "Neck"}},
                 {"head", {"Head"}},
                 {"head_top", {"Head_end"}},
                 {"l_clavicle", {"LeftShoulder"}},
                 {"l_shoulder", {"LeftArm"}},
                 {"l_elbow", {"LeftForeArm"}},
                 {"l_wrist", {"LeftHand"}},
                 {"l_hand", {"LFingers", "LeftHandIndex1", "LeftHand_end"}},
                 {"r_clavicle", {"RightShoulder"}},
                 {"r_shoulder", {"RightArm"}},
                 {"r_elbow", {"RightForeArm"}},
                 {"r_wrist", {"RightHand"}},
                 {"r_hand", {"RFingers", "RightHandIndex1", "RightHand_end"}},
                 {"l_hip", {"LeftUpLeg"}},
                 {"l_knee", {"LeftLeg"}},
                 {"l_ankle", {"LeftFoot"}},
                 {"l_toe", {"LeftToeBase"}},
                 {"l_toe_end", {"LeftToeBase_end"}},
                 {"r_hip", {"RightUpLeg"}},
                 {"r_knee", {"RightLeg"}},
                 {"r_ankle", {"RightFoot"}},
                 {"r_toe", {"RightToeBase"}},
                 {"r_toe_end", {"RightToeBase_end"}}};
  } else if (name == "3dsmax") {
    m.entries = {{"pelvis", {"Hips"}},
                 {"spine", {"Ab", "Chest"}},
                 {"chest", {"Chest2", "Chest"}},
                 {"neck", {"Neck"}},
                 {"head", {"Head"}},
                 {"head_top", {"Head_end"}},
                 {"l_clavicle", {"LeftCollar"}},
                 {"l_shoulder", {"LeftShoulder"}},
                 {"l_elbow", {"LeftElbow"}},
                 {"l_wrist", {"LeftWrist"}},
                 {"l_hand", {"LFingers", "lhand_end", "LeftWrist_end"}},
                 {"r_clavicle", {"RightCollar"}},
                 {"r_shoulder", {"RightShoulder"}},
                 {"r_elbow", {"RightElbow"}},
                 {"r_wrist", {"RightWrist"}},
                 {"r_hand", {"RFingers", "rhand_end", "RightWrist_end"}},
                 {"l_hip", {"LeftHip"}},
                 {"l_knee", {"LeftKnee"}},
                 {"l_ankle", {"LeftAnkle"}},
                 {"l_toe", {"LeftToe", "LeftToes"}},
                 {"l_toe_end", {"LeftToe_end", "LeftToes_end"}},
                 {"r_hip", {"RightHip"}},
                 {"r_knee", {"RightKnee"}},
                 {"r_ankle", {"RightAnkle"}},
                 {"r_toe", {"RightToe", "RightToes"}},
                 {"r_toe_end", {"RightToe_end", "RightToes_end"}}};
  } else {
    throw std::runtime_error(
        fmt::format("unknown built-in joint map '{}' (expected cmu or 3dsmax)", name));
  }
  return m;
}

JointMap StagecapJointMap(const Skeleton& skeleton) {
  JointMap m;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Joint& joint = skeleton.joint(j);
    const bool leaf = skeleton.Children(j).empty();
    m.entries.push_back(
        {joint.name, {leaf ? skeleton.joint(joint.parent).name + "_end" : joint.name}});
  }
  return m;
}

JointMap ParseJointMapYaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(fmt::format("{}:{}: {}", source, e.mark.line + 1, e.msg));
  }
  if (!root.IsMap())
    throw std::runtime_error(fmt::format("{}: expected a map our_joint: BvhJoint", source));
  JointMap m;
  for (const auto& kv : root) {
    const YAML::Mark mark = kv.first.Mark();
    try {
      const std::string ours = kv.first.as<std::string>();
      Candidates c;
      if (kv.second.IsScalar()) {
        c.push_back(kv.second.as<std::string>());
      } else if (kv.second.IsSequence()) {
        for (const auto& n : kv.second) c.push_back(n.as<std::string>());
      } else {
        throw std::runtime_error(
            fmt::format("{}: {}: expected a BVH joint name or a list of names", source, ours));
      }
      m.entries.push_back({ours, c});
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(fmt::format("{}:{}: expected our_joint: BvhJoint or [names]: {}",
                                           source, mark.line + 1, e.msg));
    }
  }
  return m;
}

JointMap ReadJointMap(const std::string& name_or_path) {
  if (name_or_path == "cmu" || name_or_path == "3dsmax") return BuiltinJointMap(name_or_path);
  std::ifstream in(name_or_path);
  if (!in) {
    throw std::runtime_error(fmt::format(
        "joint map '{}': not a built-in map (cmu, 3dsmax) and no such file", name_or_path));
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseJointMapYaml(ss.str(), name_or_path);
}

JointMap DetectJointMap(const BvhClip& clip, std::string* name) {
  std::string best_name;
  int best = -1;
  for (const char* n : {"cmu", "3dsmax"}) {
    int count = 0;
    for (const auto& [ours, candidates] : BuiltinJointMap(n).entries) {
      for (const auto& c : candidates) {
        if (clip.JointIndex(c) >= 0) {
          ++count;
          break;
        }
      }
    }
    if (count > best) {
      best = count;
      best_name = n;
    }
  }
  if (name != nullptr) *name = best_name;
  return BuiltinJointMap(best_name);
}

std::vector<int> ResolveJointMap(const JointMap& map, const Skeleton& skeleton,
                                 const BvhClip& clip) {
  std::vector<int> out(skeleton.num_joints(), -1);
  std::set<int> used;
  for (const auto& [ours, candidates] : map.entries) {
    const int j = skeleton.JointIndex(ours);
    if (j < 0)
      throw std::runtime_error(fmt::format("joint map: '{}' is not a joint of the skeleton", ours));
    for (const auto& c : candidates) {
      const int b = clip.JointIndex(c);
      if (b < 0 || used.contains(b)) continue;
      out[j] = b;
      used.insert(b);
      break;
    }
  }
  if (out[0] < 0) {
    throw std::runtime_error(
        fmt::format("joint map: the root '{}' is not mapped to a joint of the clip (root '{}')",
                    skeleton.joint(0).name, clip.joints[0].name));
  }
  return out;
}

bool RetargetOptions::Check() const {
  STAGECAP_CHECK_OPTION(std::abs(world_from_bvh.determinant() - 1.0) < 1e-9);
  STAGECAP_CHECK_OPTION_GE(fit_iterations, 1);
  STAGECAP_CHECK_OPTION_GT(direction_weight, 0.0);
  return true;
}

namespace {

// Fits the rotation DOFs of joint j so that R_local(q) ~ target (and its
// child bone directions ~ target's), within limits. q is warm-started.
void FitJoint(const Skeleton& s, int j, const Eigen::Matrix3d& target,
              const std::vector<Eigen::Vector3d>& child_dirs, const RetargetOptions& o,
              Eigen::VectorXd* q) {
  std::vector<int> rot;
  for (int d : s.joint(j).dofs) {
    if (s.dofs()[d].type == DofType::kRotation) rot.push_back(d);
  }
  if (rot.empty()) return;
  const double wd = std::sqrt(o.direction_weight);
  const int m = 9 + 3 * static_cast<int>(child_dirs.size());
  auto residual = [&](const Eigen::VectorXd& x, Eigen::VectorXd* r) {
    const Eigen::Matrix3d R = s.LocalRotation(j, x);
    r->resize(m);
    Eigen::Matrix3d diff = R - target;
    for (int k = 0; k < 9; ++k) (*r)(k) = diff.data()[k];
    for (size_t c = 0; c < child_dirs.size(); ++c) {
      r->segment<3>(9 + 3 * c) = wd * (R - target) * child_dirs[c];
    }
  };
  Eigen::VectorXd r, rp, rm;
  Eigen::MatrixXd J(m, rot.size());
  for (int it = 0; it < o.fit_iterations; ++it) {
    residual(*q, &r);
    for (size_t k = 0; k < rot.size(); ++k) {
      Eigen::VectorXd qp = *q, qm = *q;
      qp(rot[k]) += 1e-6;
      qm(rot[k]) -= 1e-6;
      residual(qp, &rp);
      residual(qm, &rm);
      J.col(k) = (rp - rm) / 2e-6;
    }
    const Eigen::MatrixXd H =
        J.transpose() * J + 1e-9 * Eigen::MatrixXd::Identity(rot.size(), rot.size());
    const Eigen::VectorXd step = H.ldlt().solve(-J.transpose() * r);
    for (size_t k = 0; k < rot.size(); ++k) {
      double v = (*q)(rot[k]) + step(k);
      if (o.clamp_to_limits) v = std::clamp(v, s.dofs()[rot[k]].min, s.dofs()[rot[k]].max);
      (*q)(rot[k]) = v;
    }
    if (step.norm() < 1e-10) break;
  }
}

// Joint IK on bone directions: a hinge (elbow, knee) can only follow the
// clip's limb when the joint above it has the right twist, which the
// per-joint rotation fit does not know. Projected Gauss-Newton over all DOFs
// on the residuals (p_child - p_parent) / |bone| - target, regularised
// towards the rotation-transfer solution (which fixes what directions
// cannot, such as the twist of a straight arm).
void RefineBoneDirections(const Skeleton& s, const std::vector<Eigen::Vector3d>& target,
                          const RetargetOptions& o, Eigen::VectorXd* q) {
  if (o.refine_iterations <= 0) return;
  std::vector<int> bones;
  for (int c = 1; c < s.num_joints(); ++c) {
    if (target[c].squaredNorm() > 0.5 && s.joint(c).offset_m.norm() > 1e-6) bones.push_back(c);
  }
  if (bones.empty()) return;
  const Eigen::VectorXd q0 = *q;
  const int n = s.num_dofs();
  const double reg = o.refine_regularization;
  Eigen::Matrix<double, 3, Eigen::Dynamic> Jc, Jp;
  SkeletonState st;
  for (int it = 0; it < o.refine_iterations; ++it) {
    s.ForwardKinematics(*q, &st);
    Eigen::MatrixXd H = reg * reg * Eigen::MatrixXd::Identity(n, n);
    Eigen::VectorXd g = reg * reg * (*q - q0);
    for (int c : bones) {
      const int p = s.joint(c).parent;
      const double len = s.joint(c).offset_m.norm();
      const Eigen::Vector3d r = (st.world_p[c] - st.world_p[p]) / len - target[c];
      s.PointJacobian(st, c, st.world_p[c], &Jc);
      s.PointJacobian(st, p, st.world_p[p], &Jp);
      const Eigen::Matrix<double, 3, Eigen::Dynamic> J = (Jc - Jp) / len;
      H.noalias() += J.transpose() * J;
      g.noalias() += J.transpose() * r;
    }
    // Translations do not change directions; keep them fixed.
    for (int d : s.joint(0).dofs) {
      if (s.dofs()[d].type != DofType::kRotation) {
        H.row(d).setZero();
        H.col(d).setZero();
        H(d, d) = 1;
        g(d) = 0;
      }
    }
    const Eigen::VectorXd step = H.ldlt().solve(-g);
    *q += step;
    if (o.clamp_to_limits) *q = s.ClampToLimits(*q);
    if (step.norm() < 1e-9) break;
  }
}

double LegLength(const std::vector<Eigen::Vector3d>& p, int hip, int knee, int ankle) {
  return (p[knee] - p[hip]).norm() + (p[ankle] - p[knee]).norm();
}

}  // namespace

RetargetResult Retarget(const BvhClip& clip, const Skeleton& s, const JointMap& map,
                        const RetargetOptions& o) {
  ThrowIfInvalid(o, "RetargetOptions");
  RetargetResult result;
  result.bvh_joint = ResolveJointMap(map, s, clip);
  result.frame_time_s = clip.frame_time_s;
  const std::vector<int>& bvh = result.bvh_joint;
  const Eigen::Matrix3d& M = o.world_from_bvh;

  // Mapped children of every joint, and the rest-pose correction C_j.
  std::vector<Eigen::Vector3d> rest_p_ours = s.ForwardKinematics(s.RestPose()).world_p;
  std::vector<Eigen::Matrix3d> rest_R;
  std::vector<Eigen::Vector3d> rest_p;
  clip.ForwardKinematics(-1, &rest_R, &rest_p);
  std::vector<std::vector<int>> children(s.num_joints());
  std::vector<std::vector<Eigen::Vector3d>> child_dirs(s.num_joints());  // ours, unit, rest
  std::vector<Eigen::Matrix3d> correction(s.num_joints(), Eigen::Matrix3d::Identity());
  for (int j = 0; j < s.num_joints(); ++j) {
    if (bvh[j] < 0) continue;
    std::vector<Eigen::Vector3d> theirs;
    for (int c : s.Children(j)) {
      if (bvh[c] < 0) continue;
      const Eigen::Vector3d v = M * (rest_p[bvh[c]] - rest_p[bvh[j]]);
      const Eigen::Vector3d d = s.joint(c).offset_m;
      if (v.norm() < 1e-9 || d.norm() < 1e-9) continue;  // zero-length bones carry no direction
      children[j].push_back(c);
      child_dirs[j].push_back(d.normalized());
      theirs.push_back(v.normalized());
    }
    correction[j] = AlignChildren(Eigen::Matrix3d::Identity(), child_dirs[j], theirs);
  }

  // Root translation scale: leg length ratio.
  result.translation_scale = o.translation_scale;
  const int hip = s.JointIndex("l_hip"), knee = s.JointIndex("l_knee"),
            ankle = s.JointIndex("l_ankle");
  if (result.translation_scale <= 0) {
    if (hip < 0 || knee < 0 || ankle < 0 || bvh[hip] < 0 || bvh[knee] < 0 || bvh[ankle] < 0) {
      throw std::runtime_error(
          "retarget: the left leg (l_hip, l_knee, l_ankle) must be mapped to scale the clip; "
          "set translation_scale");
    }
    const double theirs = LegLength(rest_p, bvh[hip], bvh[knee], bvh[ankle]);
    if (theirs <= 0) throw std::runtime_error("retarget: the clip's leg has zero length at rest");
    result.translation_scale = LegLength(rest_p_ours, hip, knee, ankle) / theirs;
  }

  std::vector<Eigen::Matrix3d> Rb;
  std::vector<Eigen::Vector3d> pb;
  std::vector<Eigen::Matrix3d> actual(s.num_joints());
  Eigen::VectorXd q = s.RestPose();
  std::vector<Eigen::Vector3d> bone_target(s.num_joints(), Eigen::Vector3d::Zero());
  result.poses.reserve(clip.num_frames());
  for (int f = 0; f < clip.num_frames(); ++f) {
    clip.ForwardKinematics(f, &Rb, &pb);
    for (int j = 0; j < s.num_joints(); ++j) {
      const int parent = s.joint(j).parent;
      const Eigen::Matrix3d A_parent = parent >= 0 ? actual[parent] : Eigen::Matrix3d::Identity();
      if (bvh[j] >= 0) {
        Eigen::Matrix3d T = M * Rb[bvh[j]] * M.transpose() * correction[j];
        std::vector<Eigen::Vector3d> theirs;
        for (int c : children[j]) theirs.push_back((M * (pb[bvh[c]] - pb[bvh[j]])).normalized());
        T = AlignChildren(T, child_dirs[j], theirs);
        for (size_t k = 0; k < children[j].size(); ++k)
          bone_target[children[j][k]] = T * child_dirs[j][k];
        FitJoint(s, j, A_parent.transpose() * T, child_dirs[j], o, &q);
      } else {
        for (int d : s.joint(j).dofs) {
          if (s.dofs()[d].type == DofType::kRotation) q(d) = 0.0;
        }
      }
      actual[j] = A_parent * s.LocalRotation(j, q);
    }
    // Root translation: p_world[root] = offset + t.
    const Eigen::Vector3d p_root = result.translation_scale * (M * pb[bvh[0]]);
    for (int d : s.joint(0).dofs) {
      const Dof& dof = s.dofs()[d];
      if (dof.type != DofType::kRotation) q(d) = dof.axis.dot(p_root - s.joint(0).offset_m);
    }
    RefineBoneDirections(s, bone_target, o, &q);
    result.poses.push_back(q);
  }
  return result;
}

void FitBoneLengthsToClip(const BvhClip& clip, const JointMap& map, double metres_per_unit,
                          Skeleton* skeleton) {
  const std::vector<int> bvh = ResolveJointMap(map, *skeleton, clip);
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  clip.ForwardKinematics(-1, &R, &p);
  for (int j = 1; j < skeleton->num_joints(); ++j) {
    const int parent = skeleton->joint(j).parent;
    const Eigen::Vector3d& offset = skeleton->joint(j).offset_m;
    if (bvh[j] < 0 || bvh[parent] < 0 || offset.norm() < 1e-9) continue;
    const double length = metres_per_unit * (p[bvh[j]] - p[bvh[parent]]).norm();
    if (length > 1e-6) skeleton->SetOffset(j, offset.normalized() * length);
  }
}

namespace {

// R = Rz(a) Rx(b) Ry(c); returns degrees {a, b, c}.
Eigen::Vector3d EulerZXY(const Eigen::Matrix3d& R) {
  const double sx = std::clamp(R(2, 1), -1.0, 1.0);
  const double b = std::asin(sx);
  double a, c;
  if (std::abs(sx) < 1.0 - 1e-12) {
    a = std::atan2(-R(0, 1), R(1, 1));
    c = std::atan2(-R(2, 0), R(2, 2));
  } else {
    a = std::atan2(R(1, 0), R(0, 0));
    c = 0;
  }
  return Eigen::Vector3d(a, b, c) * 180.0 / M_PI;
}

}  // namespace

BvhClip SkeletonMotionToBvh(const Skeleton& s, const std::vector<Eigen::VectorXd>& poses,
                            double frame_time_s, double units_per_m, const Eigen::Matrix3d& M) {
  BvhClip clip;
  clip.frame_time_s = frame_time_s;
  std::vector<int> bvh_of(s.num_joints(), -1);
  for (int j = 0; j < s.num_joints(); ++j) {
    BvhJoint b;
    const bool leaf = s.Children(j).empty() && j != 0;
    b.end_site = leaf;
    b.name = leaf ? s.joint(s.joint(j).parent).name + "_end" : s.joint(j).name;
    b.parent = j == 0 ? -1 : bvh_of[s.joint(j).parent];
    b.offset = j == 0 ? Eigen::Vector3d::Zero()
                      : Eigen::Vector3d(units_per_m * (M.transpose() * s.joint(j).offset_m));
    if (!leaf) {
      b.first_channel = clip.num_channels;
      if (j == 0) {
        b.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
      }
      b.channels.insert(b.channels.end(),
                        {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation});
      clip.num_channels += static_cast<int>(b.channels.size());
    }
    bvh_of[j] = static_cast<int>(clip.joints.size());
    clip.joints.push_back(b);
  }
  clip.frames.resize(poses.size(), clip.num_channels);
  SkeletonState state;
  for (size_t f = 0; f < poses.size(); ++f) {
    s.ForwardKinematics(poses[f], &state);
    for (int j = 0; j < s.num_joints(); ++j) {
      const BvhJoint& b = clip.joints[bvh_of[j]];
      if (b.end_site) continue;
      int c = b.first_channel;
      if (j == 0) {
        const Eigen::Vector3d p = units_per_m * (M.transpose() * state.world_p[0]);
        clip.frames.row(f).segment<3>(c) = p.transpose();
        c += 3;
      }
      const int parent = s.joint(j).parent;
      const Eigen::Matrix3d local =
          parent >= 0 ? Eigen::Matrix3d(state.world_R[parent].transpose() * state.world_R[j])
                      : state.world_R[j];
      clip.frames.row(f).segment<3>(c) = EulerZXY(M.transpose() * local * M).transpose();
    }
  }
  return clip;
}

}  // namespace stagecap
