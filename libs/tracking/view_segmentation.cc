#include "tracking/view_segmentation.h"

#include <algorithm>
#include <atomic>
#include <chrono>

#include <opencv2/imgcodecs.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/check.h"

namespace stagecap {

ViewSegmenters::ViewSegmenters(const Actor& actor, const std::vector<Camera>& cameras,
                               std::vector<int> views, const SegmenterOptions& options)
    : actor_(actor),
      cameras_(cameras),
      views_(std::move(views)),
      options_(options),
      num_labels_(actor.MaxLabel() + 1),
      segmenters_(cameras.size()),
      view_ms_(cameras.size(), 0.0) {
  for (int v : views_) {
    STAGECAP_CHECK(v >= 0 && v < static_cast<int>(cameras_.size()));
    segmenters_[v] = std::make_unique<MaterialSegmenter>(num_labels_, options_);
  }
}

ViewSegmenters::~ViewSegmenters() = default;

void ViewSegmenters::Reset() {
  for (auto& s : segmenters_) {
    if (!s) continue;
    s->ResetModels();
    s->SetGraphCutOptions(options_.graph_cut);
  }
  std::fill(view_ms_.begin(), view_ms_.end(), 0.0);
}

ViewSegment ViewSegmenters::SegmentView(const SegmentationRequest& request,
                                        const PriorSamples& samples, int v, const cv::Mat& image) {
  ViewSegment out;
  if (image.empty()) return out;
  const auto t0 = std::chrono::steady_clock::now();
  out.has_image = true;
  // At the segmentation's working resolution (a sensor above VGA's pixels).
  const PosePrior prior = RenderPosePrior(
      actor_, samples, SegmentationCamera(cameras_[v], options_), num_labels_, request.prior);
  MaterialSegmenter& seg = *segmenters_[v];
  if (seg.options().graph_cut.coarse_levels != request.coarse_levels) {
    GraphCutOptions cut = options_.graph_cut;
    cut.coarse_levels = request.coarse_levels;
    seg.SetGraphCutOptions(cut);
  }
  SegmentationResult r = seg.Segment(image, prior);
  out.labels = std::move(r.labels);
  out.roi = r.roi;
  out.quality = std::move(r.quality);
  out.open_pixels = r.open_pixels;
  out.free_pixels = r.free_pixels;
  out.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

void ViewSegmenters::Segment(const SegmentationRequest& request, const PriorSamples& samples,
                             const std::vector<cv::Mat>& images, std::vector<ViewSegment>* out) {
  if (request.epoch != epoch_) {
    Reset();
    epoch_ = request.epoch;
  }
  out->resize(cameras_.size());
  const int n = static_cast<int>(views_.size());
  // The views largest first (by their last time), each core pulling the
  // next one: views of unequal size balance over the cores (a fixed split
  // of 4 views into 2 + 2 idles one core when the actor is near a camera).
  std::vector<int> order = views_;
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return view_ms_[a] > view_ms_[b]; });
  std::atomic<int> next{0};
  const int workers = std::max(1, std::min(n, tbb::this_task_arena::max_concurrency()));
  // Isolated: a worker waiting inside one view's nested parallel loops
  // (OpenCV's, on TBB) must not pick up another whole view meanwhile, or
  // the first view's result waits for the second one's.
  tbb::parallel_for(0, workers, [&](int) {
    tbb::this_task_arena::isolate([&] {
      for (int i = next++; i < n; i = next++) {
        const int v = order[i];
        const cv::Mat none;
        (*out)[v] = SegmentView(request, samples, v,
                                v < static_cast<int>(images.size()) ? images[v] : none);
      }
    });
  });
  for (int v : views_) view_ms_[v] = (*out)[v].ms;
}

std::vector<unsigned char> EncodeRoiLabels(const cv::Mat& labels, const cv::Rect& roi) {
  STAGECAP_CHECK(labels.type() == CV_8U);
  std::vector<unsigned char> buf;
  const cv::Rect r = roi & cv::Rect(0, 0, labels.cols, labels.rows);
  if (r.area() == 0) return buf;
  // Fastest zlib level: label maps are long runs; level 1 is within a few
  // per cent of level 9's size at a fraction of the time.
  cv::imencode(".png", labels(r), buf, {cv::IMWRITE_PNG_COMPRESSION, 1});
  return buf;
}

bool DecodeRoiLabels(const std::vector<unsigned char>& bytes, const cv::Size& size,
                     const cv::Rect& roi, cv::Mat* labels) {
  if (size.width <= 0 || size.height <= 0 || size.width > 8192 || size.height > 8192) return false;
  *labels = cv::Mat::zeros(size, CV_8U);
  if (roi.area() == 0) return bytes.empty();
  if ((roi & cv::Rect(0, 0, size.width, size.height)) != roi) return false;
  // The PNG's own size (IHDR) before decoding: a small buffer may claim a
  // huge image.
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 33 || !std::equal(kSignature, kSignature + 8, bytes.begin())) return false;
  auto be32 = [&](size_t at) {
    return (std::uint32_t(bytes[at]) << 24) | (std::uint32_t(bytes[at + 1]) << 16) |
           (std::uint32_t(bytes[at + 2]) << 8) | std::uint32_t(bytes[at + 3]);
  };
  if (be32(16) != static_cast<std::uint32_t>(roi.width) ||
      be32(20) != static_cast<std::uint32_t>(roi.height))
    return false;
  cv::Mat crop;
  try {
    crop = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    return false;
  }
  if (crop.empty() || crop.type() != CV_8U || crop.size() != roi.size()) return false;
  crop.copyTo((*labels)(roi));
  return true;
}

}  // namespace stagecap
