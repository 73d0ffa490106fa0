#include "io/openpose.h"

#include <algorithm>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace stagecap {

std::vector<OpenPosePerson> ReadOpenPoseJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(fmt::format("{}: cannot open OpenPose JSON", path.string()));
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(fmt::format("{}: invalid JSON: {}", path.string(), e.what()));
  }
  if (!doc.is_object() || !doc.contains("people") || !doc["people"].is_array()) {
    throw FormatError(fmt::format("{}: expected an object with a \"people\" array", path.string()));
  }
  std::vector<OpenPosePerson> people;
  for (size_t p = 0; p < doc["people"].size(); ++p) {
    const auto& person = doc["people"][p];
    if (!person.is_object()) {
      throw FormatError(fmt::format("{}: people[{}]: expected an object", path.string(), p));
    }
    const auto it = person.find("pose_keypoints_2d");
    if (it == person.end()) {  // "{}": nobody associated in this frame (Pose2Sim)
      people.emplace_back();
      continue;
    }
    if (!it->is_array() || it->size() % 3 != 0) {
      throw FormatError(
          fmt::format("{}: people[{}].pose_keypoints_2d: expected 3*N numbers", path.string(), p));
    }
    OpenPosePerson out;
    for (size_t k = 0; k + 2 < it->size(); k += 3) {
      const auto& x = (*it)[k];
      const auto& y = (*it)[k + 1];
      const auto& c = (*it)[k + 2];
      if (!x.is_number() || !y.is_number() || !c.is_number()) {
        throw FormatError(
            fmt::format("{}: people[{}].pose_keypoints_2d[{}]: not a number", path.string(), p, k));
      }
      out.keypoints.push_back({{x.get<double>(), y.get<double>()}, c.get<double>()});
    }
    people.push_back(std::move(out));
  }
  return people;
}

OpenPoseSequence ReadOpenPoseDirectory(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    throw FormatError(fmt::format("{}: not a directory of OpenPose JSON files", dir.string()));
  }
  OpenPoseSequence seq;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() == ".json") {
      seq.files.push_back(entry.path());
    }
  }
  std::sort(seq.files.begin(), seq.files.end());
  if (seq.files.empty()) throw FormatError(fmt::format("{}: no .json files", dir.string()));
  for (const auto& f : seq.files) seq.frames.push_back(ReadOpenPoseJson(f));
  return seq;
}

const std::vector<std::string>& KeypointNames(KeypointLayout layout) {
  static const std::vector<std::string> kBody25 = {
      "Nose",   "Neck",    "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow",
      "LWrist", "MidHip",  "RHip",      "RKnee",  "RAnkle", "LHip",      "LKnee",
      "LAnkle", "REye",    "LEye",      "REar",   "LEar",   "LBigToe",   "LSmallToe",
      "LHeel",  "RBigToe", "RSmallToe", "RHeel"};
  // BODY_25B: 17 is the upper neck, 18 the head top (Pose2Sim calls them Neck, Head).
  static const std::vector<std::string> kBody25B = {
      "Nose",   "LEye",    "REye",      "LEar",   "REar", "LShoulder", "RShoulder",
      "LElbow", "RElbow",  "LWrist",    "RWrist", "LHip", "RHip",      "LKnee",
      "RKnee",  "LAnkle",  "RAnkle",    "Neck",   "Head", "LBigToe",   "LSmallToe",
      "LHeel",  "RBigToe", "RSmallToe", "RHeel"};
  return layout == KeypointLayout::kBody25 ? kBody25 : kBody25B;
}

KeypointLayout ParseKeypointLayout(const std::string& name) {
  if (name == "body25") return KeypointLayout::kBody25;
  if (name == "body25b") return KeypointLayout::kBody25B;
  throw std::invalid_argument(
      fmt::format("unknown keypoint layout '{}' (expected body25 or body25b)", name));
}

std::optional<CanonicalJoint> CanonicalJointFromKeypointName(const std::string& name) {
  static const std::pair<const char*, CanonicalJoint> kMap[] = {
      {"Neck", CanonicalJoint::kNeck},           {"RShoulder", CanonicalJoint::kRShoulder},
      {"RElbow", CanonicalJoint::kRElbow},       {"RWrist", CanonicalJoint::kRWrist},
      {"LShoulder", CanonicalJoint::kLShoulder}, {"LElbow", CanonicalJoint::kLElbow},
      {"LWrist", CanonicalJoint::kLWrist},       {"RHip", CanonicalJoint::kRHip},
      {"RKnee", CanonicalJoint::kRKnee},         {"RAnkle", CanonicalJoint::kRAnkle},
      {"RBigToe", CanonicalJoint::kRToe},        {"LHip", CanonicalJoint::kLHip},
      {"LKnee", CanonicalJoint::kLKnee},         {"LAnkle", CanonicalJoint::kLAnkle},
      {"LBigToe", CanonicalJoint::kLToe}};
  for (const auto& [n, j] : kMap) {
    if (name == n) return j;
  }
  return std::nullopt;
}

}  // namespace stagecap
