#include "acquisition/recorder.h"

#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <mutex>
#include <thread>

#include "core/check.h"
#include "core/logging.h"
#include "core/options.h"

namespace stagecap {

bool RecorderOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(writer_queue, 1);
  STAGECAP_CHECK_OPTION_GT(checkpoint_s, 0.0);
  STAGECAP_CHECK_OPTION_GE(checkpoint_lag_s, 0.0);
  STAGECAP_CHECK_OPTION_GT(idle_timeout_s, 0.0);
  STAGECAP_CHECK_OPTION_GE(warmup_s, 0.0);
  return true;
}

namespace {

long ProcStatusKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::strlen(key));
  return 0;
}

struct Item {
  std::int64_t frame = 0;
  TimestampNs timestamp_ns = 0;
  FrameStatus status = FrameStatus::kOk;
  FramePtr image;  // null: placeholder
};

struct WriterQueue {
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Item> items;
  bool done = false;
  std::atomic<std::int64_t> written{0};
};

}  // namespace

long PeakRssKb() { return ProcStatusKb("VmHWM:"); }
long CurrentRssKb() { return ProcStatusKb("VmRSS:"); }

RecordingStats RecordSession(CameraGroup& group, const std::filesystem::path& out,
                             const SessionInfo& info, const std::vector<Camera>& cameras,
                             const RecorderOptions& options, const std::atomic<bool>* stop) {
  ThrowIfInvalid(options, "RecorderOptions");
  const int n = group.num_cameras();
  STAGECAP_CHECK(static_cast<int>(cameras.size()) == n);
  const auto logger = GetLogger("acquisition");
  SessionWriter writer(out, info, cameras);

  RecordingStats stats;
  stats.written.assign(n, 0);
  stats.missing.assign(n, 0);
  stats.writer_dropped.assign(n, 0);
  std::vector<std::unique_ptr<WriterQueue>> queues;
  std::vector<std::thread> threads;
  std::atomic<bool> write_failed{false};
  for (int c = 0; c < n; ++c) queues.push_back(std::make_unique<WriterQueue>());
  for (int c = 0; c < n; ++c) {
    threads.emplace_back([&, c] {
      WriterQueue& q = *queues[c];
      const cv::Mat placeholder = cv::Mat::zeros(cameras[c].height, cameras[c].width, CV_8UC3);
      for (;;) {
        Item item;
        {
          std::unique_lock lock(q.mutex);
          q.cv.wait(lock, [&] { return q.done || !q.items.empty(); });
          if (q.items.empty()) return;
          item = std::move(q.items.front());
          q.items.pop_front();
        }
        try {
          const cv::Mat& image = item.image ? item.image->image : placeholder;
          writer.WriteFrame(c, item.frame, item.timestamp_ns, image, item.status);
        } catch (const std::exception& e) {
          logger->error("recording camera '{}': {}", cameras[c].name, e.what());
          write_failed = true;
          return;
        }
        item.image.reset();  // back to the camera's pool
        q.written.fetch_add(1);
      }
    });
  }

  // Recording starts at the first frameset with every started camera in it
  // (cameras open one after the other); earlier ones are discarded.
  const std::int64_t sync_dropped_before = group.sync().stats().dropped_overload;
  {
    const TimestampNs warm = MonotonicNowNs() + SecondsToNs(options.warmup_s);
    const TimestampNs give_up = warm + SecondsToNs(options.idle_timeout_s);
    while (!(stop && stop->load()) && MonotonicNowNs() < give_up) {
      auto fs = group.sync().Pop(50'000'000);
      if (!fs || MonotonicNowNs() < warm) continue;
      const auto status = group.status();
      bool all = fs->num_present() > 0;
      for (int c = 0; c < n; ++c)
        all = all && (fs->views[c] || status[c].status != GroupCameraStatus::kStreaming);
      if (all) break;
    }
  }
  const auto start_stats = group.sync().stats();
  const std::int64_t sync_dropped_start = start_stats.dropped_overload;
  std::vector<std::int64_t> late_start;
  for (const auto& c : start_stats.cameras) late_start.push_back(c.late);
  std::vector<TimestampNs> last_ts(n, 0);
  TimestampNs t0 = 0;
  std::int64_t frame = 0;
  const TimestampNs start = MonotonicNowNs();
  TimestampNs last_frameset = start;
  TimestampNs next_checkpoint = start + SecondsToNs(options.checkpoint_s);
  std::deque<std::pair<TimestampNs, std::int64_t>> history;  // (time, frames on disk everywhere)
  std::int64_t checkpointed = 0;
  auto on_disk = [&] {
    std::int64_t m = queues[0]->written.load();
    for (int c = 1; c < n; ++c) m = std::min(m, queues[c]->written.load());
    return m;
  };
  while ((options.num_frames <= 0 || frame < options.num_frames) && !(stop && stop->load()) &&
         !write_failed.load()) {
    const TimestampNs now = MonotonicNowNs();
    if (now >= next_checkpoint) {
      history.emplace_back(now, on_disk());
      std::int64_t safe = -1;
      while (!history.empty() &&
             history.front().first <= now - SecondsToNs(options.checkpoint_lag_s)) {
        safe = history.front().second;
        history.pop_front();
      }
      if (safe > checkpointed) {
        writer.Checkpoint(safe);
        checkpointed = safe;
      }
      next_checkpoint = now + SecondsToNs(options.checkpoint_s);
    }
    auto fs = group.sync().Pop(50'000'000);
    if (!fs) {
      if (MonotonicNowNs() - last_frameset > SecondsToNs(options.idle_timeout_s)) {
        logger->error("recording: no frameset for {} s, stopping", options.idle_timeout_s);
        stats.idle_timeout = true;
        break;
      }
      continue;
    }
    last_frameset = MonotonicNowNs();
    if (frame == 0) t0 = fs->timestamp_ns;
    ++stats.framesets;
    stats.complete += fs->complete();
    for (int c = 0; c < n; ++c) {
      Item item;
      item.frame = frame;
      const TimestampNs t = fs->views[c] ? fs->common_timestamp_ns[c] : fs->timestamp_ns;
      item.timestamp_ns = std::max(last_ts[c], std::max<TimestampNs>(0, t - t0));
      last_ts[c] = item.timestamp_ns;
      if (fs->views[c]) {
        item.status = fs->views[c]->meta.status == CaptureStatus::kOk ? FrameStatus::kOk
                                                                      : FrameStatus::kIncomplete;
        item.image = std::move(fs->views[c]);
      } else {
        item.status = FrameStatus::kMissing;
        ++stats.missing[c];
      }
      WriterQueue& q = *queues[c];
      {
        std::lock_guard lock(q.mutex);
        if (static_cast<int>(q.items.size()) >= options.writer_queue) {
          item.image.reset();
          item.status = FrameStatus::kDropped;
          ++stats.writer_dropped[c];
        }
        q.items.push_back(std::move(item));
        stats.max_writer_queue = std::max(stats.max_writer_queue, static_cast<int>(q.items.size()));
      }
      q.cv.notify_one();
    }
    ++frame;
  }
  for (auto& q : queues) {
    {
      std::lock_guard lock(q->mutex);
      q->done = true;
    }
    q->cv.notify_all();
  }
  for (auto& t : threads) t.join();
  writer.Close();
  for (int c = 0; c < n; ++c) stats.written[c] = queues[c]->written.load();
  const auto sync_stats = group.sync().stats();
  stats.sync_dropped = sync_stats.dropped_overload - sync_dropped_start;
  for (int c = 0; c < n; ++c) stats.sync_late.push_back(sync_stats.cameras[c].late - late_start[c]);
  stats.dropped_before_start = sync_dropped_start - sync_dropped_before;
  for (const auto& s : group.status()) stats.camera_dropped.push_back(s.stats.dropped_no_buffer);
  stats.elapsed_s = NsToSeconds(MonotonicNowNs() - start);
  stats.peak_rss_kb = PeakRssKb();
  if (write_failed) throw SessionError(fmt::format("{}: recording failed (see log)", out.string()));
  return stats;
}

}  // namespace stagecap
