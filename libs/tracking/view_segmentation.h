#pragma once
// One round of the material segmentation of the views (SPEC.md "Pose
// tracking"), split from the tracker so that it can run where the images
// are. The tracker (full method) asks once per round with a
// SegmentationRequest: the prior's sampled poses and the pose the round
// starts from. ViewSegmenters answers it in process from the views' images
// (PoseTracker's own, and a capture node's for the views it hosts); a fusion
// node answers it from its capture nodes (pipeline/node_link.h). Both run
// ViewSegmenters::SegmentView on the same inputs, so they give the same labels.
//
// State: a MaterialSegmenter per view (appearance models, previous areas).
// A request's `epoch` changes when the tracker resets; a ViewSegmenters that
// sees a new epoch resets its segmenters first, so remote views forget what
// they learned exactly when local ones do.
//
// Threading: Segment runs its views in parallel (oneTBB); one call at a time.

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/actor.h"
#include "core/camera.h"
#include "segmentation/pose_prior.h"
#include "segmentation/segmenter.h"

namespace stagecap {

struct SegmentationRequest {
  std::uint64_t epoch = 0;  // the tracker's reset count
  std::uint64_t frame = 0;  // the tracker's frame counter (1, 2, ...), for logs
  int round = 0;
  // The prior's poses (PriorSamples::poses: drawn and clamped), each of the
  // skeleton's DOF count; PriorSamplesFromPoses (pose_prior.h) skins them
  // again.
  std::vector<Eigen::VectorXd> sample_dofs;
  PosePriorOptions prior;  // what they were drawn with (rendering options)
  int coarse_levels = 0;   // the graph cut's coarse levels this round (0 = exact)
};

struct ViewSegment {
  bool has_image = false;  // false: no image of this view in the frameset
  // CV_8U labels at the segmentation's working resolution (SegmentationCamera);
  // background (0) outside roi.
  cv::Mat labels;
  cv::Rect roi;  // the solved region, pixels of `labels`; empty: no sample reaches the view
  SegmentationQuality quality;
  int open_pixels = 0, free_pixels = 0;
  double ms = 0;  // prior rendering and segmentation of this view
};

// Answers SegmentationRequests: out->size() becomes the tracker's number of
// views; a view it cannot segment (no image, not arrived) has !has_image.
class ViewSegmentation {
 public:
  virtual ~ViewSegmentation() = default;
  virtual void Segment(const SegmentationRequest& request, std::vector<ViewSegment>* out) = 0;
};

// The segmenters of some of a studio's views, in process. `actor` (as the
// tracker holds it: refined SoG) and `cameras` (all of the studio's, by
// view index) must outlive it; `views` are the indices it segments.
class ViewSegmenters {
 public:
  ViewSegmenters(const Actor& actor, const std::vector<Camera>& cameras, std::vector<int> views,
                 const SegmenterOptions& options);
  ~ViewSegmenters();

  // Resets every segmenter (a new tracker's appearance models).
  void Reset();
  // Segments each of its views v with images[v] (empty or absent: no
  // image); out is resized to cameras.size() and only its views are written.
  // samples: PriorSamplesFromPoses of the request's poses (pose_prior.h),
  // or the SamplePriorPoses they came from.
  void Segment(const SegmentationRequest& request, const PriorSamples& samples,
               const std::vector<cv::Mat>& images, std::vector<ViewSegment>* out);
  const std::vector<int>& views() const { return views_; }

 private:
  ViewSegment SegmentView(const SegmentationRequest& request, const PriorSamples& samples, int v,
                          const cv::Mat& image);

  const Actor& actor_;
  const std::vector<Camera>& cameras_;
  std::vector<int> views_;
  SegmenterOptions options_;
  int num_labels_;
  std::uint64_t epoch_ = 0;
  std::vector<std::unique_ptr<MaterialSegmenter>> segmenters_;  // by camera index (null: not ours)
  std::vector<double> view_ms_;  // last time per view (largest first)
};

// Labels of a ViewSegment's roi as bytes and back (the capture node's
// message): PNG of the roi crop. Decode returns false on a malformed buffer
// or a roi outside `size`.
std::vector<unsigned char> EncodeRoiLabels(const cv::Mat& labels, const cv::Rect& roi);
bool DecodeRoiLabels(const std::vector<unsigned char>& bytes, const cv::Size& size,
                     const cv::Rect& roi, cv::Mat* labels);

}  // namespace stagecap
