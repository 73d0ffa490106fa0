#include "io/pose_jsonl.h"

#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/check.h"

namespace stagecap {

std::string FormatPoseLine(const PoseFrame& pose) {
  std::string out = fmt::format("{{\"frame\": {}, \"timestamp_ns\": {}, \"joints\": {{", pose.frame,
                                pose.timestamp_ns);
  bool first = true;
  for (const auto& [name, p] : pose.joints) {
    if (!p.allFinite()) continue;  // never NaN in the file
    out += fmt::format("{}\"{}\": [{:.6f}, {:.6f}, {:.6f}]", first ? "" : ", ", name, p.x(), p.y(),
                       p.z());
    first = false;
  }
  out += "}}";
  return out;
}

PoseFrame ParsePoseLine(const std::string& line, const std::string& source, int line_number) {
  auto fail = [&](const std::string& msg) {
    throw FormatError(fmt::format("{}:{}: {}", source, line_number, msg));
  };
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception& e) {
    fail(fmt::format("invalid JSON: {}", e.what()));
  }
  if (!j.is_object()) fail("expected a JSON object");
  if (!j.contains("frame") || !j["frame"].is_number_integer())
    fail("\"frame\": expected an integer");
  if (!j.contains("timestamp_ns") || !j["timestamp_ns"].is_number_integer())
    fail("\"timestamp_ns\": expected an integer");
  if (!j.contains("joints") || !j["joints"].is_object()) fail("\"joints\": expected an object");
  PoseFrame p;
  p.frame = j["frame"].get<std::int64_t>();
  p.timestamp_ns = j["timestamp_ns"].get<std::int64_t>();
  for (const auto& [name, v] : j["joints"].items()) {
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
        !v[2].is_number()) {
      fail(fmt::format("\"joints\".\"{}\": expected [x, y, z]", name));
    }
    p.joints[name] = Eigen::Vector3d(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  }
  return p;
}

std::vector<PoseFrame> ReadPoseFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(fmt::format("{}: cannot open pose file", path.string()));
  std::vector<PoseFrame> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    PoseFrame p = ParsePoseLine(line, path.string(), n);
    if (!out.empty() && p.frame <= out.back().frame) {
      throw FormatError(fmt::format("{}:{}: frame {} after frame {} (frames must increase)",
                                    path.string(), n, p.frame, out.back().frame));
    }
    out.push_back(std::move(p));
  }
  return out;
}

PoseFileWriter::PoseFileWriter(const std::filesystem::path& path)
    : path_(path), out_(path, std::ios::trunc) {
  if (!out_) throw FormatError(fmt::format("{}: cannot write pose file", path.string()));
}

void PoseFileWriter::Write(const PoseFrame& pose) {
  STAGECAP_CHECK_MSG(pose.frame > last_frame_, "pose frames must increase ({} after {})",
                     pose.frame, last_frame_);
  last_frame_ = pose.frame;
  out_ << FormatPoseLine(pose) << '\n';
  out_.flush();
  if (!out_)
    throw FormatError(fmt::format("{}: write failed at frame {}", path_.string(), pose.frame));
}

}  // namespace stagecap
