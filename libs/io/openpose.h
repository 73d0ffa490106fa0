#pragma once
// Reader for OpenPose JSON keypoint files (one file per frame and camera:
// {"people": [{"pose_keypoints_2d": [x0, y0, c0, x1, y1, c1, ...]}, ...]}),
// and the keypoint layouts stagecap understands. Pixels are distorted image
// coordinates; a keypoint with confidence 0 is "not detected".

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/joints.h"
#include "io/trc.h"  // FormatError

namespace stagecap {

struct Keypoint2d {
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // pixels
  double confidence = 0;                         // 0..1, 0 = missing
};

struct OpenPosePerson {
  std::vector<Keypoint2d> keypoints;  // empty for a person object without keypoints
};

// One frame: every person in the file.
std::vector<OpenPosePerson> ReadOpenPoseJson(const std::filesystem::path& path);

struct OpenPoseSequence {
  std::vector<std::filesystem::path> files;         // sorted by name
  std::vector<std::vector<OpenPosePerson>> frames;  // frames[i] from files[i]
};

// All *.json files in `dir`, in name order (zero-padded frame numbers in the
// names of OpenPose and Pose2Sim sort correctly). Throws FormatError.
OpenPoseSequence ReadOpenPoseDirectory(const std::filesystem::path& dir);

enum class KeypointLayout { kBody25, kBody25B };

// Keypoint names of a layout, Pose2Sim's spelling (RHip, LWrist, Neck, ...),
// indexed like the JSON arrays.
const std::vector<std::string>& KeypointNames(KeypointLayout layout);
KeypointLayout ParseKeypointLayout(const std::string& name);  // "body25" | "body25b"

// The canonical joint (core/joints.h) a keypoint or marker name of OpenPose /
// Pose2Sim stands for: Neck -> neck (the shoulders' midpoint), RShoulder ->
// r_shoulder, ..., RBigToe -> r_toe; nullopt for names without a canonical
// counterpart (Nose, eyes, ears, heels, small toes, MidHip, Pose2Sim's Head).
std::optional<CanonicalJoint> CanonicalJointFromKeypointName(const std::string& name);

}  // namespace stagecap
