#pragma once
// The 19 canonical output joints of SPEC.md ("Interfaces"): snake_case names,
// world frame, metres. Every tracker output and ground-truth file uses these
// names; the internal skeleton may have more joints. "Left" is the actor's
// left. The order below is the canonical order (index = CanonicalJoint).

#include <array>
#include <optional>
#include <string_view>

namespace stagecap {

enum class CanonicalJoint : int {
  kPelvis,
  kSpine,
  kChest,
  kNeck,
  kHead,
  kLShoulder,
  kLElbow,
  kLWrist,
  kRShoulder,
  kRElbow,
  kRWrist,
  kLHip,
  kLKnee,
  kLAnkle,
  kLToe,
  kRHip,
  kRKnee,
  kRAnkle,
  kRToe,
};

inline constexpr int kNumCanonicalJoints = 19;

inline constexpr std::array<std::string_view, kNumCanonicalJoints> kCanonicalJointNames = {
    "pelvis",  "spine",      "chest",   "neck",    "head",  "l_shoulder", "l_elbow",
    "l_wrist", "r_shoulder", "r_elbow", "r_wrist", "l_hip", "l_knee",     "l_ankle",
    "l_toe",   "r_hip",      "r_knee",  "r_ankle", "r_toe"};

inline constexpr std::string_view JointName(CanonicalJoint j) {
  return kCanonicalJointNames[static_cast<int>(j)];
}

// Index of a canonical joint name, nullopt for any other name.
inline std::optional<CanonicalJoint> CanonicalJointFromName(std::string_view name) {
  for (int i = 0; i < kNumCanonicalJoints; ++i) {
    if (kCanonicalJointNames[i] == name) return static_cast<CanonicalJoint>(i);
  }
  return std::nullopt;
}

// Evaluation short names (LW, RW, LA, RA, N).
struct EvalJoint {
  std::string_view short_name;
  CanonicalJoint joint;
};
inline constexpr std::array<EvalJoint, 5> kEvalJoints = {{{"LW", CanonicalJoint::kLWrist},
                                                          {"RW", CanonicalJoint::kRWrist},
                                                          {"LA", CanonicalJoint::kLAnkle},
                                                          {"RA", CanonicalJoint::kRAnkle},
                                                          {"N", CanonicalJoint::kNeck}}};

}  // namespace stagecap
