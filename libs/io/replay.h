#pragma once
// Replay of a session as synchronized framesets: for each frame number, every
// camera's image with its timestamp, status and (when the session has them)
// 2D detections. The acquisition layer wraps this as a camera backend (paced
// at the recorded timestamps); here frames are yielded as fast as asked for.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

#include "io/session.h"

namespace stagecap {

struct FramesetView {
  cv::Mat image;  // CV_8UC3 BGR
  TimestampNs timestamp_ns = 0;
  FrameStatus status = FrameStatus::kOk;
  const PoseFrame* detections = nullptr;  // owned by the reader; null without detections
};

struct Frameset {
  std::int64_t frame = 0;
  std::vector<FramesetView> views;  // one per camera, in calibration order
};

class ReplayReader {
 public:
  explicit ReplayReader(const std::filesystem::path& session_dir, bool loop = false);
  SessionReader& session() { return session_; }
  // The next frameset, or nullopt at the end (never with loop).
  std::optional<Frameset> Next();
  void Seek(std::int64_t frame);

 private:
  SessionReader session_;
  bool loop_;
  std::int64_t next_ = 0;
};

}  // namespace stagecap
