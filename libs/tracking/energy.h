#pragma once
// Energy terms of the pose tracker (SPEC.md "Pose tracking"; Stoll et al.
// 2011 with material labels), each with its analytic gradient w.r.t. the
// skeleton DOFs (radians, metres).
//
// SoG overlap of one view: the projected model Gaussians i (centre = the
// camera projection of the 3D centre, sigma_px = sigma_m f / depth, f =
// (fx + fy) / 2) against the image Gaussians j (image_sog.h). The overlap of
// two 2D Gaussians is
//   D_ij = 2 pi s_i^2 s_j^2 / (s_i^2 + s_j^2) exp(-|m_i - m_j|^2 / (2 (s_i^2 + s_j^2)))
// and the view's energy, normalised to [0, 1],
//   E = sum_j min(sum_i sim_ij D_ij, D_jj) / sum_j D_jj
// (the clamp keeps one image Gaussian from paying several model Gaussians,
// e.g. the front and back of the torso). sim = [label_i == label_j] for
// label images, a Wendland kernel of the RGB distance for colour images (the
// BT baseline), blended with a model-side term (SogEnergyOptions::
// silhouette_weight, color_silhouette_weight). For label images both clamps are
// soft by default (SogEnergyOptions::clamp_softness: smooth, still rising
// past saturation); with softness 0 (colour images by default) they are
// hard, E is piecewise smooth and a saturated Gaussian's terms carry no
// gradient.
//
// Detections of one view: for each canonical joint with a detection,
//   E = sum_k c_k rho_k(|uv_k(theta) - d_k|^2) / sum_k c_k,
//   rho_k(e2) = s_k e2 / (e2 + tau_k^2)  (Geman-McClure, tau in pixels),
//   s_k = (tau_k / tau)^2, tau_k = tau unless the detection sets its own
// so an outlier costs at most its confidence (s_k times that for a joint
// with a wider tau_k, ViewDetections::tau_px).

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "body/skeleton.h"
#include "body/sog.h"
#include "core/camera.h"
#include "core/joints.h"
#include "detection/joint_detector.h"
#include "tracking/image_sog.h"

namespace stagecap {

enum class SogSimilarity { kLabel, kColor };

struct SogEnergyOptions {
  // Pairs farther apart than cutoff x sqrt(s_i^2 + s_j^2) are skipped
  // (their overlap is below exp(-cutoff^2 / 2) = 1.1 % of its peak at 3).
  // full on harsh: 2.83 cm over all joints at 3.5, 2.84 at 3, with 27 %
  // fewer pairs.
  double cutoff = 3.0;
  // Colour similarity (BT): Wendland phi(r) = (1 - r)^4 (4 r + 1), r = |rgb_i -
  // rgb_j| / color_radius, 0 beyond.
  double color_radius = 0.35;
  // Label images: weight w of the silhouette term, E = (1 - w) E_image + w
  // E_model with E_model = sum_i min(sum_j D_ij, D_ii) / sum_i D_ii over the
  // model Gaussians i and all (foreground) image Gaussians j. Stoll's image
  // side alone saturates once every image Gaussian is covered, so it does
  // not penalise model Gaussians spilling onto the background; any
  // foreground counts on the model side, so self-occlusion (an arm in front
  // of the shirt) costs nothing. 0 = the image side only.
  double silhouette_weight = 0.5;
  // The same for colour images (BT), with each image Gaussian counted at its
  // colour similarity: a model Gaussian should sit on a matching colour.
  // Without it a colour SoG (which tiles the background too) rewards a body
  // that moves towards a camera: its blobs grow and cover more image
  // Gaussians of a roughly similar colour.
  double color_silhouette_weight = 0.5;
  // Softness k of both clamps: min(x, c) becomes the soft minimum
  // -t log(exp(-x / t) + exp(-c / t)) with t = k c. The hard clamp (k = 0)
  // is flat wherever every Gaussian is saturated, so on clean labels its
  // optimum is a plateau a few cm wide; a soft one keeps rewarding deeper
  // coverage, which peaks where model and image Gaussians line up. The
  // tracker's energy is softer still (TrackerOptions::sog).
  double clamp_softness = 0.3;
  // The same for colour images (BT). Hard: a colour SoG has no background,
  // so a soft clamp keeps rewarding model Gaussians that sit on background
  // leaves of a similar colour. (The softness was measured on labels only.
  // bt on harsh loses the actor with either clamp, at frame 160 with 0.3 and
  // at frame 90 with 0: it has no detections to restart from.)
  double color_clamp_softness = 0.0;
  bool Check() const;
};

// An image SoG bucketed for SogOverlapEnergy's pair search (per size class
// a grid of cell lists). The image SoG does not change between the
// evaluations of one fit, so the tracker builds this once per view and fit
// instead of once per evaluation. It copies what it needs; `cutoff` must be
// the options' (checked when used).
class SogImageIndex {
 public:
  SogImageIndex(const std::vector<ImageGaussian>& image, double cutoff);
  ~SogImageIndex();
  SogImageIndex(SogImageIndex&&) noexcept;
  SogImageIndex& operator=(SogImageIndex&&) noexcept;
  struct Impl;
  const Impl& impl() const { return *impl_; }
  double cutoff() const;
  size_t size() const;  // image Gaussians indexed

 private:
  std::unique_ptr<Impl> impl_;
};

// Returns E in [0, 1] (0 when the image has no Gaussians). `gradient`, when
// non-null, receives dE/dtheta (size num_dofs, overwritten).
// `model_gradient`, when non-null, receives per model Gaussian (sog order)
// dE/d[offset_m (joint frame, 3), sigma_m] at this pose (zero for Gaussians
// behind the camera); sog_refine.h fits the body with it.
double SogOverlapEnergy(const SogBody& sog, const Skeleton& skeleton, const SkeletonState& state,
                        const Camera& camera, const std::vector<ImageGaussian>& image,
                        SogSimilarity similarity, const SogEnergyOptions& options,
                        Eigen::VectorXd* gradient,
                        std::vector<Eigen::Vector4d>* model_gradient = nullptr,
                        const SogImageIndex* index = nullptr);

// 2D joint detections of one view (pixels, distorted image coordinates).
struct ViewDetections {
  std::array<Eigen::Vector2d, kNumCanonicalJoints> uv;
  std::array<double, kNumCanonicalJoints> confidence{};  // 0 = not detected
  // Per joint, 0: the energy's tau_px. A wider one (px) for a detection
  // that other views confirm (detection_consensus.h): its cost is scaled by
  // (tau_k / tau)^2, so it pulls as a tau_px detection near the model and
  // keeps pulling when the model is far (it saturates at that scale, not 1).
  std::array<double, kNumCanonicalJoints> tau_px{};
  bool empty() const;
};

// A detector's result for one view (detection/joint_detector.h) as the
// tracker's detections; no person = no joints.
ViewDetections ToViewDetections(const JointDetection& detection);

// Where a detector puts each canonical joint relative to our skeleton's
// joint: an offset in that joint's frame (metres; zero = the detector means
// exactly our joint). BlazePose's hips, for one, sit higher and narrower
// than our hip joints; detector_offsets.h fits these on a simulated session.
using DetectorJointOffsets = std::array<Eigen::Vector3d, kNumCanonicalJoints>;
DetectorJointOffsets ZeroDetectorOffsets();

// The point a detector reports for canonical joint k: world_p[j] + world_R[j] o_k.
Eigen::Vector3d DetectedPoint(const Skeleton& skeleton, const SkeletonState& state, int k,
                              const DetectorJointOffsets* offsets);

// Returns E in [0, 1); gradient as above. offsets: null = zero.
double DetectionEnergy(const Skeleton& skeleton, const SkeletonState& state, const Camera& camera,
                       const ViewDetections& detections, double tau_px, Eigen::VectorXd* gradient,
                       const DetectorJointOffsets* offsets = nullptr);

}  // namespace stagecap
