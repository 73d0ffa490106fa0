#pragma once
// Pose prior of the segmentation (SPEC.md): N poses drawn from a Gaussian
// around the predicted pose (per-DOF sigma, grown with the recent motion),
// their material label maps rendered at reduced resolution (the actor's
// reduced mesh, or the splatted SoG body), and per label l (background
// included) H_l(x) = the share of the N maps with label l at x.
//
// Cost follows the actor's pixels: the poses are drawn and skinned once per
// frame and round for every view (SamplePriorPoses), and each view renders
// only the box its samples cover (RenderPosePrior); outside that box H_0 = 1.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/actor.h"
#include "core/camera.h"

namespace stagecap {

// How the label map of a sampled pose is drawn: splatting the SoG body
// (fast; blobby, so thin or small parts like the hair cap come out coarse) or
// rasterising the actor's reduced mesh (its true label layout).
enum class PriorRenderer { kSogSplat, kMesh };

struct PosePriorOptions {
  PriorRenderer renderer = PriorRenderer::kMesh;
  // > 0. 16 in antithetic pairs tracked as well as 50 independent draws
  // (harsh with BlazePose, all joints: 3.71 cm either way; 3.76 at 8) at a
  // third of the rasterisation (docs/tracking.md).
  int samples = 16;
  // Antithetic pairs: every second pose mirrors the previous one's offsets
  // about the predicted pose (q' = 2 q_pred - q), so each pair is centred
  // on the prediction and its label boundaries move symmetrically: the same
  // expected shares with less sampling noise per pose.
  bool antithetic = true;
  // Per rotation DOF, >= 0. Narrow: every DOF of a chain adds spread, and a
  // wide prior blurs hands and shoes below the background's share (segment
  // on harsh, 1 deg pose noise: material IoU +3-6 points from 2 to 1 deg).
  double rotation_sigma_deg = 2;
  double translation_sigma_m = 0.02;
  double motion_gain = 0.5;  // sigma += gain x |predicted per-frame change|
  // Render at this fraction of the image size, (0, 1]. The prior is a blur
  // of the samples: a quarter scored level with a half (docs/segmentation.md)
  // and costs half the rasterisation.
  double resolution_scale = 0.25;
  // At most this many pixels in the rendered image (the scale drops below
  // resolution_scale for large sensors: 1080p renders at 0.11, as many
  // pixels as VGA at 0.25; 0 = no limit).
  int max_render_pixels = 160 * 120;
  // Gaussian smoothing of the shares, sigma in pixels of the rendered
  // (reduced) image, >= 0 (0 = none): a kernel estimate over the samples
  // instead of their raw histogram.
  double smoothing_px = 0;
  std::uint64_t seed = 1;
  bool Check() const;
};

// The N sampled poses of one frame and round, posed once for every view.
struct PriorSamples {
  std::vector<Eigen::VectorXd> poses;  // the drawn DOF vectors, clamped to the joint limits
  std::vector<SkeletonState> states;
  std::vector<PosedMesh> meshes;  // the reduced mesh per sample (mesh renderer), else empty
};

// H_l inside a box of the image. roi: full-resolution pixels (empty: no
// foreground probability anywhere); h[l]: CV_32F of roi.size(), in [0, 1],
// summing to 1 per pixel (each may be a view into a larger buffer: read it
// by rows); outside roi H_0 = 1 and every other H_l = 0.
struct PosePrior {
  cv::Size image_size;
  cv::Rect roi;
  std::vector<cv::Mat> h;
  int num_labels() const { return static_cast<int>(h.size()); }
  // The maps over `rect` (image pixels; H_0 = 1 outside the prior's box).
  // Where `rect` lies inside the box they are views of `h` (no copy: they
  // share its data, so write to them only if `h` may change too).
  std::vector<cv::Mat> MapsOver(const cv::Rect& rect) const;
  // The maps at the image's full size.
  std::vector<cv::Mat> FullMaps() const;
  // The same prior from full-size maps (its box: the pixels with H_0 < 1).
  static PosePrior FromFullMaps(const std::vector<cv::Mat>& maps);
};

// Draws options.samples poses around `predicted` (seeded by options.seed and
// frame_seed: the same poses for every view) and skins the reduced mesh.
PriorSamples SamplePriorPoses(const Actor& actor, const Eigen::VectorXd& predicted,
                              const Eigen::VectorXd& velocity, const PosePriorOptions& options,
                              std::uint64_t frame_seed = 0);

// SamplePriorPoses' draws alone (clamped to the joint limits), for a caller
// that renders elsewhere (a fusion node sends them to its capture nodes).
std::vector<Eigen::VectorXd> DrawPriorPoses(const Actor& actor, const Eigen::VectorXd& predicted,
                                            const Eigen::VectorXd& velocity,
                                            const PosePriorOptions& options,
                                            std::uint64_t frame_seed = 0);

// The samples of given poses (already clamped to the joint limits): their
// kinematics and skinned meshes, as SamplePriorPoses makes them from its draws
// (a capture node rebuilds a fusion node's samples from their DOFs with it).
PriorSamples PriorSamplesFromPoses(const Actor& actor, const std::vector<Eigen::VectorXd>& poses,
                                   const PosePriorOptions& options);

// The prior of one view from the samples (thread-safe: one call per view in
// parallel is fine).
PosePrior RenderPosePrior(const Actor& actor, const PriorSamples& samples, const Camera& camera,
                          int num_labels, const PosePriorOptions& options);

// The prediction of the seed: constant velocity from the two previous poses.
Eigen::VectorXd PredictPose(const Eigen::VectorXd& previous,
                            const Eigen::VectorXd& before_previous);

// Returns one CV_32F map per label 0..num_labels-1 at the camera's full
// resolution, values in [0, 1], summing to 1 at every pixel: SamplePriorPoses
// and RenderPosePrior for one view, as full maps.
std::vector<cv::Mat> ComputePosePrior(const Actor& actor, const Eigen::VectorXd& predicted,
                                      const Eigen::VectorXd& velocity, const Camera& camera,
                                      int num_labels, const PosePriorOptions& options,
                                      std::uint64_t frame_seed = 0);

// Per pixel the label with the largest H_l (the lowest label on ties), CV_8U:
// the prior's most likely labels, i.e. the segmentation by the pose alone.
cv::Mat MostLikelyLabels(const std::vector<cv::Mat>& prior);

// The region where the prior gives any foreground probability (H_0 < 0.999),
// grown by margin_px and clipped to the image; empty when there is none.
cv::Rect PriorRegionOfInterest(const std::vector<cv::Mat>& prior, int margin_px);
cv::Rect PriorRegionOfInterest(const PosePrior& prior, int margin_px);

// A camera for `scale` times the resolution (same field of view).
Camera ScaleCamera(const Camera& camera, double scale);

}  // namespace stagecap
