#include "io/replay.h"

namespace stagecap {

ReplayReader::ReplayReader(const std::filesystem::path& dir, bool loop)
    : session_(dir), loop_(loop) {}

void ReplayReader::Seek(std::int64_t frame) {
  next_ = std::clamp<std::int64_t>(frame, 0, session_.num_frames());
}

std::optional<Frameset> ReplayReader::Next() {
  if (next_ >= session_.num_frames()) {
    if (!loop_ || session_.num_frames() == 0) return std::nullopt;
    next_ = 0;
  }
  Frameset fs;
  fs.frame = next_;
  const int n = static_cast<int>(session_.cameras().size());
  for (int c = 0; c < n; ++c) {
    FramesetView v;
    const FrameIndexEntry& e = session_.index(c)[next_];
    v.timestamp_ns = e.timestamp_ns;
    v.status = e.status;
    if (e.status != FrameStatus::kMissing) v.image = session_.ReadFrame(c, next_);
    if (session_.info().has_detections) v.detections = &session_.Detections(c)[next_];
    fs.views.push_back(std::move(v));
  }
  ++next_;
  return fs;
}

}  // namespace stagecap
