#include "pipeline/frameset_recorder.h"

#include <condition_variable>
#include <deque>
#include <mutex>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "core/check.h"
#include "core/logging.h"

namespace stagecap {

bool FramesetRecorderOptions::Check() const {
  return queue_capacity >= 1 && checkpoint_s > 0 && checkpoint_lag_s >= 0;
}

struct FramesetRecorder::CameraWriter {
  struct Item {
    std::int64_t frame = 0;
    TimestampNs timestamp_ns = 0;
    FramePtr image;  // null: placeholder
    FrameStatus status = FrameStatus::kOk;
  };
  int index = 0;
  cv::Mat black;
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Item> queue;
  bool closing = false;
  std::atomic<std::int64_t> written{0}, dropped{0}, missing{0};
  std::thread thread;
};

FramesetRecorder::FramesetRecorder(const std::filesystem::path& dir, const SessionInfo& info,
                                   const std::vector<Camera>& cameras,
                                   const FramesetRecorderOptions& options)
    : dir_(dir), options_(options), fps_(info.fps) {
  STAGECAP_CHECK(options_.Check());
  std::error_code ec;
  if (std::filesystem::exists(dir, ec) && !std::filesystem::is_empty(dir, ec))
    throw std::runtime_error(fmt::format("{}: exists and is not empty", dir.string()));
  writer_ = std::make_unique<SessionWriter>(dir, info, cameras);
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
    auto w = std::make_unique<CameraWriter>();
    w->index = c;
    w->black = cv::Mat::zeros(cameras[c].height, cameras[c].width, CV_8UC3);
    CameraWriter* raw = w.get();
    w->thread = std::thread([this, raw] {
      for (;;) {
        CameraWriter::Item item;
        {
          std::unique_lock<std::mutex> lock(raw->mutex);
          raw->cv.wait(lock, [&] { return raw->closing || !raw->queue.empty(); });
          if (raw->queue.empty()) return;
          item = std::move(raw->queue.front());
          raw->queue.pop_front();
        }
        try {
          writer_->WriteFrame(raw->index, item.frame, item.timestamp_ns,
                              item.image ? item.image->image : raw->black, item.status);
          ++raw->written;
        } catch (const std::exception& e) {
          GetLogger("recorder")->error("{}: camera {}: {}", dir_.string(), raw->index, e.what());
        }
      }
    });
    cameras_.push_back(std::move(w));
  }
  checkpointer_ = std::thread([this] { Checkpointer(); });
}

FramesetRecorder::~FramesetRecorder() { Stop(); }

void FramesetRecorder::Push(const SyncedFrameset& fs) {
  STAGECAP_CHECK(!stopped_);
  STAGECAP_CHECK(fs.views.size() == cameras_.size());
  if (first_ns_ < 0) first_ns_ = fs.timestamp_ns;
  const std::int64_t frame = framesets_++;
  const TimestampNs t = std::max<TimestampNs>(0, fs.timestamp_ns - first_ns_);
  for (size_t c = 0; c < cameras_.size(); ++c) {
    CameraWriter& w = *cameras_[c];
    CameraWriter::Item item;
    item.frame = frame;
    item.timestamp_ns = t;
    if (!fs.views[c]) {
      item.status = FrameStatus::kMissing;
      ++w.missing;
    } else {
      item.image = fs.views[c];
      item.status = fs.views[c]->meta.status == CaptureStatus::kOk ? FrameStatus::kOk
                                                                   : FrameStatus::kIncomplete;
    }
    {
      std::lock_guard<std::mutex> lock(w.mutex);
      if (item.image && static_cast<int>(w.queue.size()) >= options_.queue_capacity) {
        item.image.reset();  // the placeholder keeps the frame numbering
        item.status = FrameStatus::kDropped;
        ++w.dropped;
      }
      w.queue.push_back(std::move(item));
    }
    w.cv.notify_one();
  }
}

void FramesetRecorder::Checkpointer() {
  std::deque<std::pair<TimestampNs, std::int64_t>> history;  // (time, frames on disk)
  while (!stop_.load()) {
    std::this_thread::sleep_for(std::chrono::duration<double>(options_.checkpoint_s));
    if (stop_.load()) break;
    std::int64_t on_disk = framesets_.load();
    for (const auto& w : cameras_) on_disk = std::min<std::int64_t>(on_disk, w->written.load());
    const TimestampNs now = MonotonicNowNs();
    history.emplace_back(now, on_disk);
    while (history.size() > 1 && now - history[1].first >= SecondsToNs(options_.checkpoint_lag_s))
      history.pop_front();
    if (now - history.front().first >= SecondsToNs(options_.checkpoint_lag_s)) {
      try {
        writer_->Checkpoint(history.front().second);
      } catch (const std::exception& e) {
        GetLogger("recorder")->error("{}: checkpoint: {}", dir_.string(), e.what());
      }
    }
  }
}

FramesetRecorderStats FramesetRecorder::stats() const {
  FramesetRecorderStats s;
  s.framesets = framesets_.load();
  for (const auto& w : cameras_) {
    s.written.push_back(w->written.load());
    s.dropped.push_back(w->dropped.load());
    s.missing.push_back(w->missing.load());
  }
  return s;
}

FramesetRecorderStats FramesetRecorder::Stop() {
  if (stopped_) return stats();
  stopped_ = true;
  stop_.store(true);
  if (checkpointer_.joinable()) checkpointer_.join();
  for (auto& w : cameras_) {
    {
      std::lock_guard<std::mutex> lock(w->mutex);
      w->closing = true;
    }
    w->cv.notify_one();
    if (w->thread.joinable()) w->thread.join();
  }
  writer_->Close();
  return stats();
}

}  // namespace stagecap
