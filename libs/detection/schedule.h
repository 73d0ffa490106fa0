#pragma once
// When to run the 2D detector on a view, so that detection never holds the
// frame rate back. In the service each view's detector runs in that view's
// node, in parallel with its segmentation; when a detector run takes longer
// than the frame budget, the view detects only every k-th frame (k =
// ceil(measured ms / budget ms), up to max_stride) and the tracker uses the
// last detection in between (its age is given, so w_d can fall with it).
// Times in milliseconds; frames are 0-based frame numbers, increasing.
// One instance per view; not thread-safe.

#include <cstdint>

namespace stagecap {

struct DetectionScheduleOptions {
  double frame_budget_ms = 33.3;  // time a view may spend on detection per frame, > 0
  int max_stride = 8;             // detect at least every max_stride frames, >= 1
  double smoothing = 0.2;         // weight of a new measurement in the running mean, (0, 1]
  bool Check() const;
};

class DetectionSchedule {
 public:
  explicit DetectionSchedule(const DetectionScheduleOptions& options = {});

  // True when the detector should run on `frame`.
  bool ShouldRun(std::int64_t frame) const;
  // Reports a detector run on `frame` that took `ms`.
  void Report(std::int64_t frame, double ms);
  // Current stride k (1 = every frame) and the running mean of the run time.
  int stride() const { return stride_; }
  double mean_ms() const { return mean_ms_; }
  // Frames since the last run (0 on a frame that ran), -1 before any run.
  std::int64_t Age(std::int64_t frame) const { return last_run_ < 0 ? -1 : frame - last_run_; }

 private:
  DetectionScheduleOptions options_;
  double mean_ms_ = 0;
  int stride_ = 1;
  std::int64_t last_run_ = -1;
};

}  // namespace stagecap
