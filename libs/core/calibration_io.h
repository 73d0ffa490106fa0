#pragma once
// Reading and writing multi-camera calibrations.
//
// calibration.toml (SPEC.md "Calibration", the layout of anipose and Pose2Sim):
// one table per camera, in file order,
//
//   [cam_01]
//   name = "cam_01"
//   size = [ 640, 480 ]                                  # width, height (px)
//   matrix = [ [ fx, 0, cx ], [ 0, fy, cy ], [ 0, 0, 1 ] ]
//   distortions = [ k1, k2, p1, p2 ]                     # optionally k3;
//                                                        # fisheye: k1..k4
//   rotation = [ rx, ry, rz ]        # Rodrigues, world -> camera
//   translation = [ tx, ty, tz ]     # metres, world -> camera
//   fisheye = false
//
// Any other top-level table that is not a camera (e.g. Pose2Sim's
// [metadata]) is ignored. Unknown keys inside a camera table are logged as
// warnings. Every error is a CalibrationError whose message names the file,
// the camera table and the field, e.g.
//   "calib.toml: [cam_02].matrix: expected 3 rows of 3 numbers, got 2 rows".
//
// OpenCV FileStorage (YAML/XML) import covers the files written by OpenCV's
// calibration samples and most hand-written ones:
//  - single camera: camera_matrix | cameraMatrix | K,
//    distortion_coefficients | dist_coeffs | distCoeffs | D,
//    image_width + image_height | image_size | imageSize,
//    optional extrinsics rvec | R (3x1 Rodrigues or 3x3) and tvec | T;
//  - stereo: M1, D1, M2, D2 and optionally R, T (camera 2 from camera 1;
//    camera 1 defines the world frame).
// Distortion vectors of 4, 5, 8, 12 or 14 coefficients are accepted when
// every coefficient beyond k3 is zero (the rational/thin-prism/tilt models are
// not supported and are rejected with a clear error).

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <vector>

#include "core/camera.h"

namespace stagecap {

class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads calibration.toml. Throws CalibrationError.
std::vector<Camera> ReadCalibrationToml(const std::filesystem::path& path);
// Parses TOML text; `source_name` is used in error messages.
std::vector<Camera> ParseCalibrationToml(std::string_view text, const std::string& source_name);

// Writes calibration.toml (numbers with round-trip precision, so a write/read
// cycle is bit-exact). Table keys are cam_01, cam_02, ... in vector order.
// Throws CalibrationError when the file cannot be written.
void WriteCalibrationToml(const std::vector<Camera>& cameras, const std::filesystem::path& path);
std::string FormatCalibrationToml(const std::vector<Camera>& cameras);

// Reads an OpenCV FileStorage calibration (.yml, .yaml, .xml, .json). When the
// file gives no image size, `fallback_size` (width, height) is used; without
// either it is an error. Throws CalibrationError.
std::vector<Camera> ReadOpenCvCalibration(const std::filesystem::path& path,
                                          std::optional<Eigen::Vector2i> fallback_size = {});

// Dispatches on the extension: .toml -> ReadCalibrationToml, .yml/.yaml/.xml/.json
// -> ReadOpenCvCalibration.
std::vector<Camera> ReadCalibration(const std::filesystem::path& path,
                                    std::optional<Eigen::Vector2i> fallback_size = {});

// Checks that cameras are usable (positive size and focal lengths, finite
// parameters, unique names). Throws CalibrationError naming `source_name`,
// the camera and the field.
void ValidateCameras(const std::vector<Camera>& cameras, const std::string& source_name);

}  // namespace stagecap
