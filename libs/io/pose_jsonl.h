#pragma once
// Pose files (SPEC.md "Pose files"): one JSON object per line, one line per
// frame, in frame order:
//   {"frame": 12, "timestamp_ns": 400000000, "joints": {"neck": [x, y, z], ...}}
// World frame, metres. A joint that could not be estimated is omitted (never
// NaN). The same layout with [u, v, confidence] (pixels) serves 2D joints
// (ground truth per camera, detections).

#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/time.h"
#include "io/trc.h"  // FormatError

namespace stagecap {

struct PoseFrame {
  std::int64_t frame = 0;
  TimestampNs timestamp_ns = 0;
  std::map<std::string, Eigen::Vector3d> joints;  // name -> [x, y, z] (or [u, v, c])
};

std::string FormatPoseLine(const PoseFrame& pose);
// Throws FormatError naming `source` and `line_number`.
PoseFrame ParsePoseLine(const std::string& line, const std::string& source, int line_number);

// Reads a whole file; throws FormatError (file, line) on malformed lines or
// frames out of order.
std::vector<PoseFrame> ReadPoseFile(const std::filesystem::path& path);

// Appends lines, flushing each one so a crash loses at most the current line.
class PoseFileWriter {
 public:
  explicit PoseFileWriter(const std::filesystem::path& path);  // throws FormatError
  void Write(const PoseFrame& pose);
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  std::int64_t last_frame_ = -1;
};

}  // namespace stagecap
