#include "tools/stagecap/keypoint_dirs.h"

#include <algorithm>
#include <cctype>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "core/logging.h"

namespace stagecap::cli {
namespace {

std::string Normalize(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c)) out += static_cast<char>(std::tolower(c));
  }
  return out;
}

}  // namespace

std::vector<std::filesystem::path> MatchKeypointDirs(const std::vector<Camera>& cameras,
                                                     const std::filesystem::path& root) {
  std::error_code ec;
  if (!std::filesystem::is_directory(root, ec)) {
    throw std::runtime_error(
        fmt::format("{}: --keypoints must be a directory with one "
                    "sub-directory of JSON files per camera",
                    root.string()));
  }
  std::vector<std::filesystem::path> dirs;
  for (const auto& e : std::filesystem::directory_iterator(root)) {
    if (e.is_directory()) dirs.push_back(e.path());
  }
  std::sort(dirs.begin(), dirs.end());
  std::vector<std::filesystem::path> matched;
  for (const Camera& c : cameras) {
    std::vector<std::filesystem::path> hits;
    for (const auto& d : dirs) {
      if (Normalize(d.filename().string()).rfind(Normalize(c.name), 0) == 0) hits.push_back(d);
    }
    if (hits.size() != 1) break;
    matched.push_back(hits[0]);
  }
  if (matched.size() == cameras.size()) return matched;
  if (dirs.size() == cameras.size()) {
    GetLogger("calibration")
        ->warn(
            "{}: keypoint folders do not carry the camera names; pairing "
            "them with the cameras in sorted order",
            root.string());
    return dirs;
  }
  throw std::runtime_error(
      fmt::format("{}: found {} keypoint folders for {} cameras and could not pair them by name",
                  root.string(), dirs.size(), cameras.size()));
}

}  // namespace stagecap::cli
