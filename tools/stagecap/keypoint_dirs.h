#pragma once
// Pairing of per-camera keypoint folders (OpenPose JSON, one folder per
// camera) with the cameras of a calibration: shared by calib-check and
// calibrate.

#include <filesystem>
#include <vector>

#include "core/camera.h"

namespace stagecap::cli {

// Pairs every camera with a keypoint directory: by name ("cam_01" ~
// "cam01_json"), else by sorted order when the counts agree. Throws
// std::runtime_error naming `root` otherwise.
std::vector<std::filesystem::path> MatchKeypointDirs(const std::vector<Camera>& cameras,
                                                     const std::filesystem::path& root);

}  // namespace stagecap::cli
