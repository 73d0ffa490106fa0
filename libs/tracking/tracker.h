#pragma once
// The pose tracker (SPEC.md "Pose tracking"): per frame,
//   predict (constant velocity) -> fit the prediction to the detections
//   alone (full; TrackerOptions::detection_guided_prior) -> segment every
//   view with the pose prior of that estimate -> image SoG per view -> fit
//   the skeleton -> re-segment with the refined pose -> fit again (K rounds),
// fusing per view the SoG overlap of the material labels (weight w_s) and the
// 2D joint detections (weight w_d), with joint-limit and temporal
// (acceleration) penalties:
//
//   F(theta) = sum_v [ -w_s,v E_sog,v(theta) + w_d,v E_det,v(theta) ]
//              + limit_weight sum_d excess_d(theta)^2
//              + smooth_weight sum_d (theta_d - predicted_d)^2
//              + self_penetration.weight E_pen(theta)
//
// minimised by L-BFGS (Ceres GradientProblemSolver, Wolfe line search) from
// the current estimate with a fixed iteration budget: the SoG term is not a
// sum of squares (min clamp), so Gauss-Newton does not apply to it; all
// gradients are analytic (energy.h). The result is clamped to the limits.
//
// Methods: kBt (colour image SoG only, Stoll's tracker; the model colours
// are taken from the first frame, sog_colors.h), kBtDet (+ detections),
// kFull (material labels + detections + adaptive weights, K rounds).
//
// Adaptive weights: per view a reliability r in [0, 1] from the
// segmentation's quality signals (agreement with the prior, label-area
// change, both against the view's usual level); w_s follows r (falls fast, recovers slowly) and w_d
// rises as w_s falls: w_d = 1 + detection_boost (1 - w_s).
//
// Not thread-safe; views are segmented in parallel (oneTBB) inside Track.

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/actor.h"
#include "core/camera.h"
#include "segmentation/pose_prior.h"
#include "segmentation/segmenter.h"
#include "tracking/detection_consensus.h"
#include "tracking/energy.h"
#include "tracking/image_sog.h"
#include "tracking/left_right.h"
#include "tracking/self_penetration.h"
#include "tracking/skeleton_fit.h"
#include "tracking/sog_colors.h"
#include "tracking/sog_refine.h"
#include "tracking/triangulate.h"
#include "tracking/view_segmentation.h"

namespace stagecap {

enum class TrackingMethod { kBt, kBtDet, kFull };

// Where the actor is in a view, from the model's projection at the pose a
// round starts from (and, for full, the pose prior's footprint): kNoImage
// (the view's image is missing), kOutOfView (nothing of the model falls in
// the image, or the prior is empty: the view adds no SoG term), kClipped
// (the footprint crosses the image border: only the visible part is
// segmented and fitted), kInView. It is where the model is, not whether the
// image shows the actor there: the segmentation takes its appearance models
// from the prior, so an actor gone from a view the track still covers is
// seen through the adaptive weights (reliability) and the detections.
enum class ActorVisibility { kNoImage, kOutOfView, kClipped, kInView };
const char* ActorVisibilityName(ActorVisibility v);
TrackingMethod ParseTrackingMethod(const std::string& name);  // bt | bt_det | full; throws
const char* TrackingMethodName(TrackingMethod m);

struct AdaptiveWeightOptions {
  bool enabled = true;
  double drop_rate = 0.6;      // w_s <- w_s + rate (r - w_s) when r < w_s
  double recover_rate = 0.15;  // ... when r > w_s
  // r = 1 - (usual prior IoU - prior IoU)+ / iou_drop_scale
  //       - (area change - usual area change)+ / area_change_scale
  // with area change = changed label area / foreground area since the
  // previous frame, "usual" = running means per view
  double iou_drop_scale = 0.15;
  double area_change_scale = 0.3;
  double usual_rate = 0.05;  // running mean of the view's prior IoU
  double detection_boost = 2.0;
  double min_weight = 0.05;
  bool Check() const;
};

// Recovery when the fit and the detections disagree for several frames
// (a limb locked in a wrong local optimum, e.g. after a dark phase): each
// frame the detections are triangulated robustly (RANSAC over views); a
// joint whose model position is further than distance_m from a joint
// triangulated by at least min_views inlier views is "in disagreement".
// After `frames` consecutive frames with a disagreement the pose is re-fitted
// to the triangulated joints (warm start from the current pose; from scratch
// when at least restart_joints disagree at once: the whole fit collapsed) and
// refined by one more fit to the views. Needs detections (not kBt).
struct RecoveryOptions {
  bool enabled = true;
  double distance_m = 0.10;  // > 0
  int frames = 3;            // >= 1
  int min_views = 3;         // >= 2
  int restart_joints = 8;    // >= 1
  bool Check() const;
};

// Per-limb re-initialisation (issue 23): after a frame's fit, a limb (arm:
// shoulder, elbow, wrist; leg: hip, knee, ankle, toe) with a joint whose
// robust triangulation (at least min_inliers views agreeing) is more than
// distance_m from the model gets hypotheses: the limb fitted to the
// triangulated joints (inverse kinematics, the rest of the body held where
// it is, with hold_weight) from the current pose and from the limb's upper
// and lower segments at rest (shoulder and elbow, or hip and knee). Model
// and triangulation are compared at the detector's points
// (detection_offsets_m).
// The hypothesis with the lowest full energy F (tracker.h) wins if it beats
// the current pose, and the frame's fit is redone from it. Unlike the
// recovery (3 frames of disagreement, the whole body re-fitted), it acts in
// the frame and only where the energy agrees. Needs detections.
//
// A limb whose end (wrist, ankle) only one view detects has no
// triangulation, and one view fixes it only up to its depth along that
// view's ray: its hypotheses are ray_samples points of the ray spaced
// evenly over where it passes within reach of the limb's root (shoulder or
// hip; ray_reach x the model's limb length), the end fitted there by the
// same inverse kinematics (the rest held, the middle joint free) and scored
// by the same F. 0 = none.
struct LimbHypothesisOptions {
  bool enabled = true;
  double distance_m = 0.08;  // > 0
  int min_inliers = 2;       // >= 2
  double hold_weight = 4.0;  // > 0, against the triangulated joints' 1
  int ray_samples = 9;       // >= 0
  double ray_reach = 0.98;   // (0, 1]
  // Iterations of the frame's fit a hypothesis gets before it is compared
  // with the fit (for the ray, only the ray's best by F); 0: compared as
  // inverse kinematics left it. 5 moved the tables both ways (BlazePose
  // harsh 3.05 -> 3.10 cm, kicks 3.55 -> 3.51, fast_turns 2.17 -> 2.32;
  // simulated detector_dropout 2.39 -> 2.49 with a 21-frame loss), at the
  // cost of a fit per hypothesis (docs/tracking.md).
  int refine_iterations = 0;  // >= 0
  bool Check() const;
};

struct TrackerOptions {
  TrackingMethod method = TrackingMethod::kFull;
  int rounds = 2;  // K (full); bt / bt_det fit once
  // Rounds 2..K run only when the previous round's fit moved some canonical
  // joint by at least this much from the pose its prior was centred on
  // (otherwise the new prior, and so the labels, would hardly change);
  // 0 = always run K rounds. At 3 cm full ran 1.78 rounds per frame on
  // harsh (2.84 -> 2.83 cm over all joints) and 1.19 on stage_lights (1.46
  // -> 1.49 cm) (docs/tracking.md).
  double next_round_min_shift_m = 0.03;
  // L-BFGS iterations per fit. full on harsh: 2.83 cm over all joints at 25,
  // 2.87 at 15, in 0.7 x the time.
  int iterations = 15;
  // L-BFGS iterations of the detection-guided fit that centres the first
  // prior (detections only; 0 = `iterations`).
  int guide_iterations = 0;
  // Global w_s of the colour SoG (bt, bt_det). The SoG energy is normalised
  // per view, so one limb moves it far less than its detections move
  // theirs; full on the first 100 frames of stage_lights / 150 of harsh,
  // mean error over all joints: 1.54 / 3.06 cm at 1, 1.51 / 3.02 at 3, 1.49
  // / 3.05 at 5 (bt_det 1.53 / 3.14), before the detection consensus.
  double sog_weight = 3.0;
  // Global w_s of the label SoG (full). The detection consensus makes the
  // detections pull harder; with BlazePose, full over all joints on
  // stage_lights / harsh / kicks_131: 2.99 / 3.56 / 4.08 cm at 3, 2.92 /
  // 3.46 / 3.96 at 5, 2.80 / 3.44 / 3.78 at 8, 2.59 / 3.45 / 3.70 at 12
  // (with losses of 10 frames); simulated detector_dropout 2.93 / 2.82 /
  // 2.71 at 3 / 5 / 8 (docs/tracking.md).
  double label_sog_weight = 8.0;
  double detection_weight = 1.0;
  double detection_tau_px = 8.0;
  // Where the detector's points sit relative to our joints (energy.h).
  DetectorJointOffsets detection_offsets_m = ZeroDetectorOffsets();
  double smooth_weight = 0.05;
  double limit_weight = 100.0;
  int roi_margin_px = 40;  // image SoG region around the predicted projection
  ImageSogOptions image_sog;
  // The SoG terms, with label clamps softer than SogEnergyOptions' 0.3: full
  // over all joints, harsh 2.49 -> 2.21 cm, harsh with BlazePose 3.41 ->
  // 3.05 at 0.8 (0.5: 2.36 / -; 1.2: 2.12, but a wrist lost for 37 frames in
  // a detector_dropout seed) (docs/tracking.md). The SoG body is refined with
  // SogEnergyOptions' softness (RefineActorSogForTracking).
  SogEnergyOptions sog = {.clamp_softness = 0.8};
  SegmenterOptions segmenter;
  // Round 1's prior (around the prediction): 12 poses in antithetic pairs
  // where the prediction was fitted to detections (guided). Against 16, all
  // joints: stage_lights simulated 1.47 / 1.46 cm, harsh 2.82 / 2.78,
  // BlazePose 2.94 / 3.00 and 3.67 / 3.75, for a fifth less segmentation
  // (docs/tracking.md). `stagecap segment` keeps PosePriorOptions' 16 (its
  // prior is centred on a noisy pose, not on a fit to detections).
  PosePriorOptions prior = [] {
    PosePriorOptions p;
    p.samples = 12;
    return p;
  }();
  // The prior in a frame with detections in fewer than 2 views (nothing to
  // triangulate: the labels alone carry the pose): this many independent
  // draws, as SPEC.md's method has it. Without any detections full drifted
  // on stage_lights to 10.3 cm over all joints with 16 antithetic samples,
  // 6.7 with 32 and 4.9-5.0 with 50, while with detections 16 tracked as
  // well as 50 (docs/tracking.md). 0 = `prior` in every frame.
  int prior_samples_without_detections = 50;
  // In such a frame the graph cut solves every pixel at full resolution
  // (segmenter.graph_cut.coarse_levels 0). Without any detections full on
  // stage_lights drifted to 5.9-8.9 cm over all joints with the banded cut
  // (band 2-3 px), 4.63 with the full-resolution one; with detections the
  // banded cut held the tables (docs/tracking.md).
  bool exact_cut_without_detections = true;
  double refined_prior_sigma_deg = 1.0;  // rounds 2.. (around the refined pose)
  AdaptiveWeightOptions adaptive;
  RobustTriangulationOptions triangulation;
  RecoveryOptions recovery;
  // Refine the actor's SoG against its mesh when the actor file has not
  // been (sog_refine.h; about 2 s at start-up). The tracker keeps its own
  // copy of the actor.
  bool refine_sog = true;
  SogRefineOptions sog_refine;
  // bt, bt_det: take the model Gaussians' colours from the first tracked
  // frame's images at the starting pose (sog_colors.h; Stoll et al.), not
  // from the actor file's albedo, which ignores the light and the cameras.
  bool learn_colors = true;
  // full: fit the prediction to the frame's detections alone before the
  // first segmentation, and centre its prior on that pose.
  bool detection_guided_prior = true;
  // The prior's motion gain (PosePriorOptions::motion_gain) in a frame whose
  // prediction was fitted to detections in at least 2 views: the fit has
  // already taken up most of the extrapolation error the gain covers, so the
  // extra spread only blurs the prior. At 0 instead of 0.5: stage_lights /
  // harsh simulated 1.45 / 2.79 cm (1.49 / 2.84), BlazePose 2.91 / 3.76
  // (2.94 / 3.71), with 16% fewer pixels to solve (docs/tracking.md).
  double guided_motion_gain = 0.0;
  SogColorOptions colors;
  // Each view's left/right assignment checked against the prediction before
  // the detections enter the fit (left_right.h).
  LeftRightOptions left_right;
  // Then, against the frame's robust triangulation: detections other views
  // confirm pull harder, those that contradict a consensus are dropped
  // (detection_consensus.h; uses `triangulation`).
  DetectionConsensusOptions consensus;
  LimbHypothesisOptions limbs;
  // The share of its per-frame velocity that a limb's prediction keeps when
  // fewer than 2 views detect its elbow/knee or wrist/ankle (1 = constant
  // velocity, as the rest of the body; 0 = where it was).
  double unobserved_velocity_gain = 0.5;
  // In a frame whose prediction was fitted to detections (guided), the
  // prior's motion gain for such a limb's DOFs (the others take
  // guided_motion_gain); 0 = guided_motion_gain for all. detector_dropout,
  // full, all joints: 3.10 cm at 0.5, 2.93 at 1, 3.10 at 2; its longest
  // loss 15 / 5 / 12 frames (docs/tracking.md).
  double unobserved_motion_gain = 1.0;
  // + self_penetration.weight x E_pen (self_penetration.h) in F.
  SelfPenetrationOptions self_penetration;
  bool Check() const;
};

struct TrackerInput {
  std::vector<cv::Mat> images;             // per view, CV_8UC3 BGR; empty = view missing
  std::vector<ViewDetections> detections;  // per view (may be empty vector)
  // The full method's segmentation of the views: null = from `images` (this
  // tracker's own segmenters); else asked from there (a fusion node's capture
  // nodes: `images` may then be empty). Not owned; used during Track only.
  ViewSegmentation* segmentation = nullptr;
};

struct TrackerResult {
  Eigen::VectorXd dofs;
  bool initialised_now = false;              // this frame started the track
  int recovered_joints = 0;                  // > 0: this frame re-fitted to the triangulation
  int left_right_swaps = 0;                  // views whose detections had left/right swapped
  DetectionConsensusStats consensus;         // view-joint detections confirmed / dropped
  int limb_resets = 0;                       // limbs re-initialised (LimbHypothesisOptions)
  std::vector<double> w_s, w_d;              // per view
  std::vector<SegmentationQuality> quality;  // per view, round 1 (full)
  std::vector<double> reliability;           // per view, r of the adaptive weights
  std::vector<cv::Mat> labels;               // per view, last round (full)
  std::vector<ActorVisibility> visibility;   // per view, last round
  int rounds = 0;                            // segment-fit rounds run
  int prior_samples = 0;  // poses drawn for round 1's prior (full; 0 otherwise)
  // Coarse levels of round 1's graph cut (full: 0 when the frame took the
  // exact cut; -1 otherwise).
  int cut_levels = -1;
  double ms_segmentation = 0, ms_image_sog = 0, ms_optimisation = 0;
  // Pixels the segmentation solved, summed over views and rounds (full): its
  // regions of interest (image pixels), their open spans and what was left
  // to the graph cut (working-resolution pixels; SegmentationResult).
  double roi_pixels = 0, open_pixels = 0, cut_pixels = 0;
  double final_cost = 0;
};

// One fit of F(theta) (above) from `start`: what PoseTracker does per round.
// image_sog[v] / detections[v] / w_s[v] / w_d[v] belong to cameras[v].
Eigen::VectorXd FitPoseToViews(const Actor& actor, const std::vector<Camera>& cameras,
                               const TrackerOptions& options, const Eigen::VectorXd& start,
                               const Eigen::VectorXd& predicted,
                               const std::vector<std::vector<ImageGaussian>>& image_sog,
                               SogSimilarity similarity,
                               const std::vector<ViewDetections>& detections,
                               const std::vector<double>& w_s, const std::vector<double>& w_d,
                               double* final_cost = nullptr);

// EnsureSogRefined (sog_refine.h) with the energy these options track with,
// when options.refine_sog. Actor files written by `stagecap simulate` and
// `stagecap actor build` are refined already.
bool RefineActorSogForTracking(Actor* actor, const TrackerOptions& options = {});

// Hypotheses for a limb (root, middle, end, tip: shoulder, elbow, wrist,
// wrist or hip, knee, ankle, toe) whose end one view detects at uv (pixels,
// distorted): the limb's end moved to n points of that pixel's ray, spaced
// evenly over where the ray passes within reach x the limb's length (root to
// middle to end at base) of the root, by inverse kinematics from base (the
// rest of the body held with hold_weight, the middle joint free). The ray is
// of the detector's point (offsets), moved onto the joint at base. Empty
// when the ray misses that sphere or n <= 0.
std::vector<Eigen::VectorXd> LimbPosesAlongRay(const Skeleton& skeleton, const Camera& camera,
                                               const Eigen::Vector2d& uv,
                                               const std::array<CanonicalJoint, 4>& limb,
                                               const Eigen::VectorXd& base,
                                               const DetectorJointOffsets& offsets, double reach,
                                               double hold_weight, int n);

class PoseTracker {
 public:
  // `cameras` must outlive the tracker; the actor is copied (and its SoG
  // refined, see TrackerOptions::refine_sog).
  PoseTracker(const Actor& actor, const std::vector<Camera>& cameras,
              const TrackerOptions& options = {});
  ~PoseTracker();

  // Starts (or restarts) the track at a known pose.
  void Initialize(const Eigen::VectorXd& dofs);
  // Forgets the track and everything learned from frames (appearance
  // models, adaptive weights, learned colours): the state of a new tracker,
  // with the buffers kept.
  void Reset();
  // One Track on a synthetic frame, then Reset: the actor rendered standing
  // where the cameras look, its joints projected as detections. What stays
  // is what that frame warmed: the heap it grew, the caches, the code pages,
  // the thread pools and the libraries' first-call set-ups, so the first
  // real frame costs a steady frame plus the start of the track (measured in
  // docs/service.md). Returns the frame's wall time (ms); a failure is
  // logged at debug level and only leaves the tracker reset.
  double WarmUp();
  bool initialised() const { return !history_.empty(); }

  // One frame. Without a track it initialises from the detections (robust
  // triangulation, then a skeleton fit); throws std::runtime_error when that
  // is impossible (too few joints triangulated).
  TrackerResult Track(const TrackerInput& input);

 private:
  // LimbHypothesisOptions: *current replaced (and re-fitted, its cost in
  // *final_cost) when a hypothesis wins; returns the limbs re-initialised.
  int ReinitialiseLimbs(
      const std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints>& triangulated,
      const Eigen::VectorXd& predicted, const std::vector<std::vector<ImageGaussian>>& image_sog,
      SogSimilarity similarity, const std::vector<ViewDetections>& detections,
      const std::vector<double>& w_s, const std::vector<double>& w_d, Eigen::VectorXd* current,
      double* final_cost);

  Actor actor_;
  SogBody initial_sog_;  // actor_.sog as constructed (Reset undoes learned colours)
  const std::vector<Camera>& cameras_;
  TrackerOptions options_;
  std::unique_ptr<ViewSegmenters> local_;  // every view's, from TrackerInput::images
  std::uint64_t epoch_ = 0;                // Reset count (SegmentationRequest::epoch)
  std::vector<double> w_s_;
  std::vector<double> usual_iou_, usual_change_;
  std::vector<std::vector<double>> previous_area_;
  bool colors_learned_ = false;
  int disagreement_frames_ = 0;           // consecutive frames with a joint in disagreement
  std::vector<Eigen::VectorXd> history_;  // last poses, newest last (at most 2)
  std::uint64_t frame_ = 0;
  bool warming_up_ = false;  // WarmUp's frame: its start is logged at debug level
};

}  // namespace stagecap
