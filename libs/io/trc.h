#pragma once
// Reader for .trc marker files (OpenSim / Pose2Sim / Motion Analysis text
// format): 5 header lines (PathFileType; DataRate... names; their values;
// "Frame#  Time  <marker names>"; "X1 Y1 Z1 ..."), then one tab-separated row
// per frame. Units "mm" are converted to metres. Empty cells (missing
// markers) become std::nullopt. Coordinates stay in the file's own frame;
// Pose2Sim writes Y-up, see calibration/reprojection_check.h for aligning it
// with a calibration's world frame.

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace stagecap {

class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TrcData {
  double data_rate_hz = 0;
  std::vector<std::string> marker_names;
  std::vector<int> frame_numbers;  // as written (Pose2Sim starts at 1)
  std::vector<double> times_s;
  // positions[frame][marker], metres, in the file's frame.
  std::vector<std::vector<std::optional<Eigen::Vector3d>>> positions;

  int num_frames() const { return static_cast<int>(positions.size()); }
  // Index of a marker, or -1.
  int MarkerIndex(const std::string& name) const;
};

// Throws FormatError naming the file and line.
TrcData ReadTrc(const std::filesystem::path& path);

}  // namespace stagecap
