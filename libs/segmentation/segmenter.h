#pragma once
// Lighting-invariant material segmentation of one view (SPEC.md):
//   E(L) = sum_i Ep_i(l_i) Ea_i(l_i) + sum_{i~j} Eij(l_i, l_j)
// with the pose prior Ep = 1 - H_l (pose_prior.h), the appearance cost Ea =
// Mahalanobis distance of Phi = [s sin h, s cos h, s] (features.h; of the
// grey-world white-balanced frame, plus a relative brightness) to each
// material's model (geometric median + covariance of the features where the
// prior is confident, H_l > t), the background's model in the augmented
// feature [Phi, Ea(l_1), ..., Ea(l_{L-1})], and contrast-sensitive Potts
// smoothness lambda exp(-|I_i - I_j|^2 / (2 sigma^2)) [l_i != l_j] with
// sigma^2 the mean squared neighbour difference (GrabCut), minimised by
// alpha-expansion (graph_cut.h). Only a region of interest is solved: the
// bounding box of the pixels the prior gives any foreground probability,
// plus a margin; the rest is background.
//
// Data term: (1 - H + prior_floor) x min(Ea + appearance_floor, cap): a pure
// product lets a zero prior veto a label however well it matches, and an
// unbounded distance lets one outlier channel dominate.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "segmentation/appearance.h"
#include "segmentation/features.h"
#include "segmentation/graph_cut.h"
#include "segmentation/pose_prior.h"

namespace stagecap {

struct SegmenterOptions {
  FeatureOptions features;
  // One coarse level of graph_cut.h's banded cut: a third less cut time,
  // material IoU per phase within 0.005 of the full-resolution cut (more
  // levels were no faster; docs/segmentation.md).
  GraphCutOptions graph_cut = [] {
    GraphCutOptions g;
    g.coarse_levels = 1;
    return g;
  }();
  double confident_prior = 0.8;  // X_l = {x : H_l(x) > t}, t lowered to 0.7 x peak for small parts
  // Samples per material model (subsampled). 1000 scored as 3000 on
  // stage_lights and harsh (within 0.002 per phase).
  int max_samples = 1000;
  // Samples of the background's mixture (4 components in 9 dimensions).
  // 3000 instead of 1000 kept studio_constant's white shoes off its white
  // floor (materials 0.899 -> 0.913; shoes 0.70 -> 0.79) but the tracker
  // did worse with it on harsh (full, all joints: simulated 2.80 -> 2.87,
  // BlazePose 3.70 -> 3.93) and it costs about 1 ms per view.
  int max_background_samples = 1000;
  double regularization = 1e-3;  // added to the materials' covariances
  // Added to the background mixture's covariances; smaller than the
  // materials'. Mean material IoU per phase (1 deg pose noise) at 1e-3 (=
  // the materials'), 1e-4, 3e-5, 1e-5:
  //   harsh           0.784/0.744/0.813/0.783  0.807/0.769/0.832/0.807  -  0.810/0.778/0.831/0.812
  //   studio_constant 0.920                    0.923                  0.908  0.887
  //   stage_lights    0.898/0.897/0.917        0.897/0.895/0.916        -  0.883/0.875/0.894
  // (the materials' at 1e-5 too: harsh 0.773-0.801; both at 1e-2: 0.696-0.775).
  double background_regularization = 1e-4;
  double forget = 0.3;  // weight of the current frame's model
  // The floor decides how far the appearance can overrule a confident prior
  // (at H = 1 the cost is floor x Ea, at H = 0 (1 + floor) x Ea). Mean
  // material IoU per phase, 1 deg pose noise, with roi_margin_px 4:
  //   floor  studio_constant  stage_lights       harsh
  //   0.2    0.921            0.907/0.902/0.924  0.824/0.796/0.846/0.827
  //   0.3    0.917            0.908/0.906/0.926  0.830/0.804/0.850/0.833
  //   0.6    0.897            -                  0.842/0.817/0.859/0.841
  // (0.05 with margin 12: 0.920, 0.899/0.895/0.916, 0.809/0.782/0.834/0.812).
  // Higher floors let the white shoes spread over the equally white floor
  // of studio_constant (shoes IoU 0.83 at 0.05, 0.79 at 0.3, 0.69 at 0.6).
  double prior_floor = 0.3;
  double appearance_floor = 0.5;
  double appearance_cap = 50.0;
  // lambda of the contrast-sensitive Potts term. Large: the term is
  // exp(-|dI|^2 / 2 sigma^2), so across real edges a cut stays cheap while
  // inside smooth regions label noise is suppressed (measured on stage_lights
  // with 1 deg pose noise: mean material IoU 0.75 at 0.8, 0.77 at 1.5, 0.83
  // at 8, 0.85 at 12-16).
  double smoothness = 12.0;
  // Margin of the solved region around the prior's footprint, and how far a
  // material may reach beyond the farthest of the prior's samples (px). At
  // prior_floor 0.6 on harsh, 4 instead of 12 px: 0.839/0.817/0.856/0.837 ->
  // 0.842/0.817/0.859/0.841 and shoes on studio_constant 0.57 -> 0.69.
  int roi_margin_px = 4;
  // Grey-world white balance of the frame before the features (not in the
  // RGB baseline). Hue and saturation are invariant to the light's level,
  // not to its colour: with the models fitted on the first frame and kept
  // (segment --fixed-models), harsh's warm-flood phase scored 0.357 mean
  // material IoU without and 0.778 with it (1 deg pose noise). Re-estimated
  // every frame: harsh 0.807/0.769/0.832/0.807 -> 0.809/0.782/0.834/0.812,
  // stage_lights level, studio_constant 0.923 -> 0.920.
  bool white_balance = true;
  bool rgb_features = false;  // baseline: Mahalanobis in RGB (no brightness invariance)
  // Weight of the relative brightness channel w log(V / median V) added to
  // Phi (0 = Phi alone, as in SPEC.md): Phi maps every achromatic material
  // (white shoes, dark hair, grey floor) to the same point.
  double relative_brightness_weight = 0.3;
  bool use_prior = true;  // baseline: appearance + smoothness only
  // Re-estimate the appearance models every frame (false: fit them on the
  // first frame with a prior and keep them, the no-prior baseline).
  bool refit_models = true;
  // The background is cluttered: its model is a mixture of this many
  // Gaussians in the augmented feature space (k-means seeded by the previous
  // frame's centres; Ea = the smallest Mahalanobis distance). 1 = SPEC.md's
  // single model.
  int background_components = 4;
  // Solve at this fraction of the image resolution (1 = full); the labels
  // come back by nearest neighbour. Pixel options (roi_margin_px) apply at
  // the solved resolution.
  double solve_scale = 1.0;
  // With solve_scale 1: a ROI of more pixels than this is solved at the
  // scale that brings it to this size (labels back by nearest neighbour), so
  // a view never costs more than a whole VGA frame whatever the sensor (0 =
  // no limit). VGA views are never reduced: at 120 000 some of harsh's were,
  // and full's error over all joints rose 2.80 -> 2.86 cm.
  int max_roi_pixels = 640 * 480;
  // With solve_scale 1: an image of more pixels than this is segmented at
  // the scale that brings the whole image to this size (its ROI resized,
  // labels back by nearest neighbour), so a high-resolution sensor costs
  // about what a VGA one does: the actor's pixels at that scale, not the
  // sensor's (0 = no limit). VGA and smaller views are never reduced.
  int working_pixels = 640 * 480;
  // Gaussian blur of the image before the features (0 = none). Sensor noise
  // in dark light makes hue and saturation noisy; on harsh (1 deg pose
  // noise) 1 px raised the dark phase's material IoU 0.718 -> 0.744 and left
  // stage_lights level (0.898-0.917); 2 px was worse than 1.
  double feature_blur_sigma_px = 1.0;
  // Keep the per-label data costs and appearance distances in the result
  // (diagnostics; costs a copy per label).
  bool keep_costs = false;
  bool Check() const;
};

struct SegmentationQuality {
  std::vector<double> area;         // pixels per label
  std::vector<double> area_change;  // |area - previous| / max(previous, 1)
  double prior_iou = 0;             // foreground IoU with the prior's most likely labels
  double energy_per_pixel = 0;      // of the ROI; pixels only the background may take count 0
};

struct SegmentationResult {
  cv::Mat labels;  // CV_8U
  SegmentationQuality quality;
  double ms_features = 0, ms_appearance = 0, ms_graph_cut = 0;
  cv::Rect roi;         // the solved region; outside it every pixel is background
  int open_pixels = 0;  // ROI pixels on the open spans (some material possible)
  int free_pixels = 0;  // ROI pixels left to the cut after its exact reduction (graph_cut.h)
  // With options.keep_costs: per label, the data cost Ep x Ea and the
  // appearance distance Ea over the ROI (CV_32F, roi.size()).
  std::vector<cv::Mat> data_cost, appearance_distance;
};

// The camera to render a view's pose prior for: `camera` itself up to
// options.working_pixels pixels, above that the same view at the scale that
// brings it to working_pixels (ScaleCamera), so that the prior comes at the
// resolution the segmentation works at and no full-resolution maps are made.
Camera SegmentationCamera(const Camera& camera, const SegmenterOptions& options);

// Stateful per view: appearance models and previous areas carry over.
class MaterialSegmenter {
 public:
  MaterialSegmenter(int num_labels, const SegmenterOptions& options = {});

  // image: CV_8UC3 BGR; prior: num_labels labels (pose_prior.h), of the
  // image's size, or of a smaller size with the same aspect (rendered for
  // SegmentationCamera's camera): the segmentation then runs at the prior's
  // resolution on the image's ROI resized to it, labels back by nearest
  // neighbour. Only the prior's box (plus the margin) is solved.
  SegmentationResult Segment(const cv::Mat& image, const PosePrior& prior);
  // The same with num_labels full-size CV_32F maps.
  SegmentationResult Segment(const cv::Mat& image, const std::vector<cv::Mat>& prior);

  // models()[0] summarises the background (mean and covariance of all its
  // samples); background_mixture() holds the components its distance uses.
  const std::vector<AppearanceModel>& models() const { return models_; }
  // Forgets what frames taught it (appearance models, previous areas), as a
  // new segmenter with the same options; keeps its buffers.
  void ResetModels();
  // The graph cut's options for the next calls (e.g. the tracker's exact
  // cut in frames without detections); checked.
  void SetGraphCutOptions(const GraphCutOptions& options);
  const SegmenterOptions& options() const { return options_; }
  const std::vector<AppearanceModel>& background_mixture() const { return background_; }

 private:
  SegmentationResult SegmentWithSmallerPrior(const cv::Mat& image, const PosePrior& prior);
  // frame: the whole frame (its mean colour: the white balance; timed with the features).
  SegmentationResult SegmentAtFullResolution(const cv::Mat& image, const PosePrior& prior,
                                             const cv::Mat& frame);
  int num_labels_;
  SegmenterOptions options_;
  std::vector<AppearanceModel> models_;      // 0: background (augmented), 1..: materials
  std::vector<AppearanceModel> background_;  // the background's mixture components
  std::vector<double> previous_area_;
  // Per-frame buffers kept between frames (no allocation in the steady state).
  std::vector<float> feature_planes_, brightness_, distances_;
  std::vector<int> sample_pixels_, span_begin_, span_end_;
  std::vector<cv::Mat> support_;  // per material: where the prior allows it
  GridEnergy energy_;             // the cut's energy over the ROI, rebuilt every call
};

}  // namespace stagecap
