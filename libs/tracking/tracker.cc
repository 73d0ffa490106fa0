#include "tracking/tracker.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "body/render.h"
#include "core/logging.h"
#include "core/options.h"
#include "tracking/lbfgs.h"

namespace stagecap {
namespace {

// The limbs' canonical joints, root first (arms: shoulder, elbow, wrist,
// the wrist repeated; legs: hip, knee, ankle, toe).
constexpr std::array<std::array<CanonicalJoint, 4>, 4> kLimbJoints = {{
    {CanonicalJoint::kLShoulder, CanonicalJoint::kLElbow, CanonicalJoint::kLWrist,
     CanonicalJoint::kLWrist},
    {CanonicalJoint::kRShoulder, CanonicalJoint::kRElbow, CanonicalJoint::kRWrist,
     CanonicalJoint::kRWrist},
    {CanonicalJoint::kLHip, CanonicalJoint::kLKnee, CanonicalJoint::kLAnkle, CanonicalJoint::kLToe},
    {CanonicalJoint::kRHip, CanonicalJoint::kRKnee, CanonicalJoint::kRAnkle, CanonicalJoint::kRToe},
}};

// The one view that detects the limb's end (limb[2]), or -1 (none or several).
int SingleDetectingView(const std::vector<ViewDetections>& detections,
                        const std::array<CanonicalJoint, 4>& limb) {
  int view = -1, n = 0;
  for (int v = 0; v < static_cast<int>(detections.size()); ++v) {
    if (detections[v].confidence[static_cast<int>(limb[2])] > 0) {
      view = v;
      ++n;
    }
  }
  return n == 1 ? view : -1;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// F(theta) of tracker.h for Ceres' L-BFGS.
class TrackingObjective : public ceres::FirstOrderFunction {
 public:
  TrackingObjective(const Actor& actor, const std::vector<Camera>& cameras, const TrackerOptions& o,
                    const Eigen::VectorXd& predicted,
                    const std::vector<std::vector<ImageGaussian>>& image_sog,
                    SogSimilarity similarity, const std::vector<ViewDetections>& detections,
                    const std::vector<double>& w_s, const std::vector<double>& w_d)
      : actor_(actor),
        cameras_(cameras),
        o_(o),
        predicted_(predicted),
        image_sog_(image_sog),
        similarity_(similarity),
        detections_(detections),
        w_s_(w_s),
        w_d_(w_d) {
    if (o.self_penetration.weight > 0)
      penetration_pairs_ = SelfPenetrationPairs(actor.sog, actor.skeleton);
    // The pair search's index of each view's image SoG, once per fit.
    index_.resize(image_sog.size());
    tbb::parallel_for(0, static_cast<int>(image_sog.size()), [&](int v) {
      if (!image_sog[v].empty()) index_[v].emplace(image_sog[v], o.sog.cutoff);
    });
  }

  int NumParameters() const override { return actor_.skeleton.num_dofs(); }

  bool Evaluate(const double* parameters, double* cost, double* gradient) const override {
    const Skeleton& sk = actor_.skeleton;
    const int D = sk.num_dofs();
    const Eigen::Map<const Eigen::VectorXd> q(parameters, D);
    const SkeletonState state = sk.ForwardKinematics(q);
    // The views in parallel (their terms are independent), summed in view
    // order so the result does not depend on the scheduling.
    const int V = static_cast<int>(cameras_.size());
    view_f_.assign(V, 0.0);
    view_g_.resize(V);
    tbb::parallel_for(0, V, [&](int v) {
      Eigen::VectorXd& gv = view_g_[v];
      gv.setZero(D);
      Eigen::VectorXd gt(D);
      if (v < static_cast<int>(image_sog_.size()) && w_s_[v] > 0 && !image_sog_[v].empty()) {
        const double e =
            SogOverlapEnergy(actor_.sog, sk, state, cameras_[v], image_sog_[v], similarity_, o_.sog,
                             gradient ? &gt : nullptr, nullptr, index_[v] ? &*index_[v] : nullptr);
        view_f_[v] -= w_s_[v] * e;
        if (gradient) gv -= w_s_[v] * gt;
      }
      if (v < static_cast<int>(detections_.size()) && w_d_[v] > 0 && !detections_[v].empty()) {
        const double e =
            DetectionEnergy(sk, state, cameras_[v], detections_[v], o_.detection_tau_px,
                            gradient ? &gt : nullptr, &o_.detection_offsets_m);
        view_f_[v] += w_d_[v] * e;
        if (gradient) gv += w_d_[v] * gt;
      }
    });
    Eigen::VectorXd g = Eigen::VectorXd::Zero(D);
    double f = 0;
    for (int v = 0; v < V; ++v) {
      f += view_f_[v];
      if (gradient) g += view_g_[v];
    }
    if (!penetration_pairs_.empty()) {
      Eigen::VectorXd gp(D);
      f += o_.self_penetration.weight *
           SelfPenetrationEnergy(actor_.sog, sk, state, penetration_pairs_,
                                 o_.self_penetration.radius_scale, gradient ? &gp : nullptr);
      if (gradient) g += o_.self_penetration.weight * gp;
    }
    for (int d = 0; d < D; ++d) {
      const Dof& dof = sk.dofs()[d];
      const double over = q(d) > dof.max ? q(d) - dof.max : (q(d) < dof.min ? q(d) - dof.min : 0);
      f += o_.limit_weight * over * over;
      g(d) += 2 * o_.limit_weight * over;
      const double dp = q(d) - predicted_(d);
      f += o_.smooth_weight * dp * dp;
      g(d) += 2 * o_.smooth_weight * dp;
    }
    *cost = f;
    if (gradient) Eigen::Map<Eigen::VectorXd>(gradient, D) = g;
    return std::isfinite(f);
  }

 private:
  const Actor& actor_;
  const std::vector<Camera>& cameras_;
  const TrackerOptions& o_;
  const Eigen::VectorXd& predicted_;
  const std::vector<std::vector<ImageGaussian>>& image_sog_;
  SogSimilarity similarity_;
  const std::vector<ViewDetections>& detections_;
  const std::vector<double>& w_s_;
  const std::vector<double>& w_d_;
  std::vector<std::optional<SogImageIndex>> index_;     // per view (none: no image SoG)
  std::vector<std::pair<int, int>> penetration_pairs_;  // SelfPenetrationPairs (weight > 0)
  // Per-view terms of one evaluation (Ceres evaluates one point at a time).
  mutable std::vector<double> view_f_;
  mutable std::vector<Eigen::VectorXd> view_g_;
};

// The model's footprint in the view (2 sigma of every projected Gaussian,
// plus margin px), clipped to the image; *unclipped (optional) before the
// clipping (empty when no Gaussian projects).
cv::Rect ProjectedBox(const Actor& actor, const Eigen::VectorXd& q, const Camera& cam, int margin,
                      cv::Rect* unclipped = nullptr) {
  std::vector<Gaussian2d> g2;
  ProjectSog(actor.sog, actor.skeleton.ForwardKinematics(q), cam, &g2);
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const Gaussian2d& g : g2) {
    if (!g.mean_px.allFinite() || !std::isfinite(g.sigma_px)) continue;
    x0 = std::min(x0, g.mean_px.x() - 2 * g.sigma_px);
    y0 = std::min(y0, g.mean_px.y() - 2 * g.sigma_px);
    x1 = std::max(x1, g.mean_px.x() + 2 * g.sigma_px);
    y1 = std::max(y1, g.mean_px.y() + 2 * g.sigma_px);
  }
  if (unclipped) *unclipped = cv::Rect();
  if (x1 < x0) return {};  // no (finite) Gaussian in front of the camera
  // Bounded before the conversion: a Gaussian far outside (or nearly in the
  // camera's plane) must not overflow int.
  const double limit = 4.0 * std::max(cam.width, cam.height) + margin;
  auto bound = [&](double v) { return std::clamp(v, -limit, limit); };
  x0 = bound(x0), y0 = bound(y0), x1 = bound(x1), y1 = bound(y1);
  cv::Rect r(static_cast<int>(x0) - margin, static_cast<int>(y0) - margin,
             static_cast<int>(x1 - x0) + 2 * margin, static_cast<int>(y1 - y0) + 2 * margin);
  if (unclipped) *unclipped = r;
  return r & cv::Rect(0, 0, cam.width, cam.height);
}

ActorVisibility Visibility(const cv::Rect& unclipped, const cv::Rect& clipped) {
  if (clipped.area() == 0) return ActorVisibility::kOutOfView;
  return clipped == unclipped ? ActorVisibility::kInView : ActorVisibility::kClipped;
}

}  // namespace

TrackingMethod ParseTrackingMethod(const std::string& name) {
  if (name == "bt") return TrackingMethod::kBt;
  if (name == "bt_det") return TrackingMethod::kBtDet;
  if (name == "full") return TrackingMethod::kFull;
  throw std::invalid_argument("unknown tracking method '" + name + "' (bt, bt_det, full)");
}

const char* ActorVisibilityName(ActorVisibility v) {
  switch (v) {
    case ActorVisibility::kNoImage:
      return "no_image";
    case ActorVisibility::kOutOfView:
      return "out_of_view";
    case ActorVisibility::kClipped:
      return "clipped";

    case ActorVisibility::kInView:
      return "in_view";
  }
  return "?";
}

const char* TrackingMethodName(TrackingMethod m) {
  switch (m) {
    case TrackingMethod::kBt:
      return "bt";
    case TrackingMethod::kBtDet:
      return "bt_det";
    case TrackingMethod::kFull:
      return "full";
  }
  return "?";
}

std::vector<Eigen::VectorXd> LimbPosesAlongRay(const Skeleton& sk, const Camera& camera,
                                               const Eigen::Vector2d& uv,
                                               const std::array<CanonicalJoint, 4>& limb,
                                               const Eigen::VectorXd& base,
                                               const DetectorJointOffsets& offsets, double reach,
                                               double hold_weight, int n) {
  std::vector<Eigen::VectorXd> poses;
  if (n <= 0) return poses;
  const SkeletonState state = sk.ForwardKinematics(base);
  const auto joints = sk.CanonicalPositions(state);
  const int root = static_cast<int>(limb[0]), mid = static_cast<int>(limb[1]);
  const int end = static_cast<int>(limb[2]);
  const double radius =
      reach * ((joints[mid] - joints[root]).norm() + (joints[end] - joints[mid]).norm());
  const Ray3d ray = camera.CastRay(uv);
  const Eigen::Vector3d d = ray.direction_world.normalized();
  const Eigen::Vector3d origin =
      ray.origin_world + joints[end] - DetectedPoint(sk, state, end, &offsets);
  const double b = d.dot(joints[root] - origin);
  const double c = (joints[root] - origin).squaredNorm() - radius * radius;
  if (b * b - c <= 0) return poses;
  const double half = std::sqrt(b * b - c);
  const double t0 = std::max(0.0, b - half), t1 = b + half;
  CanonicalTargets targets;
  for (int k = 0; k < kNumCanonicalJoints; ++k) targets[k] = {joints[k], hold_weight};
  for (CanonicalJoint k : limb) targets[static_cast<int>(k)] = PointTarget{};
  targets[root] = {joints[root], hold_weight};
  for (int i = 0; i < n; ++i) {
    const double t = n == 1 ? 0.5 * (t0 + t1) : t0 + (t1 - t0) * i / (n - 1);
    targets[end] = {origin + t * d, 1.0};
    poses.push_back(FitSkeletonToTargets(sk, targets, base).dofs);
  }
  return poses;
}

bool AdaptiveWeightOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(drop_rate, 0.0);
  STAGECAP_CHECK_OPTION_LE(drop_rate, 1.0);
  STAGECAP_CHECK_OPTION_GT(recover_rate, 0.0);
  STAGECAP_CHECK_OPTION_LE(recover_rate, 1.0);
  STAGECAP_CHECK_OPTION_GT(area_change_scale, 0.0);
  STAGECAP_CHECK_OPTION_GT(iou_drop_scale, 0.0);
  STAGECAP_CHECK_OPTION_GT(usual_rate, 0.0);
  STAGECAP_CHECK_OPTION_GE(detection_boost, 0.0);
  STAGECAP_CHECK_OPTION_GE(min_weight, 0.0);
  return true;
}

bool RecoveryOptions::Check() const {
  return distance_m > 0 && frames >= 1 && min_views >= 2 && restart_joints >= 1;
}

bool LimbHypothesisOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(distance_m, 0.0);
  STAGECAP_CHECK_OPTION_GE(min_inliers, 2);
  STAGECAP_CHECK_OPTION_GT(hold_weight, 0.0);
  STAGECAP_CHECK_OPTION_GE(ray_samples, 0);
  STAGECAP_CHECK_OPTION_GE(refine_iterations, 0);
  STAGECAP_CHECK_OPTION_GT(ray_reach, 0.0);
  STAGECAP_CHECK_OPTION_LE(ray_reach, 1.0);
  return true;
}

bool TrackerOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(rounds, 1);
  STAGECAP_CHECK_OPTION_GE(next_round_min_shift_m, 0.0);

  STAGECAP_CHECK_OPTION_GE(iterations, 1);
  STAGECAP_CHECK_OPTION_GE(sog_weight, 0.0);
  STAGECAP_CHECK_OPTION_GE(label_sog_weight, 0.0);
  STAGECAP_CHECK_OPTION_GE(detection_weight, 0.0);
  STAGECAP_CHECK_OPTION_GT(detection_tau_px, 0.0);
  STAGECAP_CHECK_OPTION_GE(smooth_weight, 0.0);
  STAGECAP_CHECK_OPTION_GE(limit_weight, 0.0);
  STAGECAP_CHECK_OPTION_GE(roi_margin_px, 0);
  if (!recovery.Check()) return false;
  if (refine_sog && !sog_refine.Check()) return false;
  STAGECAP_CHECK_OPTION(colors.Check());
  STAGECAP_CHECK_OPTION(left_right.Check());
  STAGECAP_CHECK_OPTION(consensus.Check());
  STAGECAP_CHECK_OPTION(limbs.Check());
  STAGECAP_CHECK_OPTION(self_penetration.Check());
  STAGECAP_CHECK_OPTION_GE(unobserved_velocity_gain, 0.0);
  STAGECAP_CHECK_OPTION_LE(unobserved_velocity_gain, 1.0);
  STAGECAP_CHECK_OPTION_GE(unobserved_motion_gain, 0.0);
  STAGECAP_CHECK_OPTION(image_sog.Check());
  STAGECAP_CHECK_OPTION(sog.Check());
  STAGECAP_CHECK_OPTION(segmenter.Check());
  STAGECAP_CHECK_OPTION(prior.Check());
  STAGECAP_CHECK_OPTION_GE(prior_samples_without_detections, 0);
  STAGECAP_CHECK_OPTION_GE(guided_motion_gain, 0.0);
  STAGECAP_CHECK_OPTION_GE(guide_iterations, 0);
  STAGECAP_CHECK_OPTION_GT(refined_prior_sigma_deg, 0.0);
  STAGECAP_CHECK_OPTION(adaptive.Check());
  STAGECAP_CHECK_OPTION(triangulation.Check());
  return true;
}

bool RefineActorSogForTracking(Actor* actor, const TrackerOptions& options) {
  if (!options.refine_sog) return false;
  SogRefineOptions ro = options.sog_refine;
  ro.energy = options.sog;  // refined for the energy it will be tracked with,
  // but with SogEnergyOptions' clamps: a softer clamp keeps rewarding deeper
  // coverage, and fitted to its own mesh with it the body swells (at 0.8 the
  // Gaussians grew by 15 % and moved 48 mm, against 1 % and 24 mm at 0.3).
  ro.energy.clamp_softness = SogEnergyOptions{}.clamp_softness;
  return EnsureSogRefined(actor, ro);
}

PoseTracker::PoseTracker(const Actor& actor, const std::vector<Camera>& cameras,
                         const TrackerOptions& options)
    : actor_(actor), cameras_(cameras), options_(options) {
  ThrowIfInvalid(options_, "TrackerOptions");
  RefineActorSogForTracking(&actor_, options_);
  initial_sog_ = actor_.sog;
  std::vector<int> views(cameras.size());
  for (size_t v = 0; v < cameras.size(); ++v) views[v] = static_cast<int>(v);
  local_ = std::make_unique<ViewSegmenters>(actor_, cameras_, views, options_.segmenter);
  Reset();  // the per-view state and the track: a new tracker's
}

void PoseTracker::Reset() {
  const size_t V = cameras_.size();
  actor_.sog = initial_sog_;
  ++epoch_;  // the views' segmenters reset at their next request
  w_s_.assign(V, 1.0);
  usual_iou_.assign(V, -1.0);
  usual_change_.assign(V, 0.0);
  previous_area_.assign(V, {});
  colors_learned_ = false;
  disagreement_frames_ = 0;
  history_.clear();
  frame_ = 0;
}

namespace {

// The point nearest to every camera's optical axis (least squares), where
// a studio's cameras look; nullopt when the axes are parallel.
std::optional<Eigen::Vector3d> WhereCamerasLook(const std::vector<Camera>& cameras) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Camera& c : cameras) {
    const Eigen::Vector3d centre = c.CenterWorld();
    const Eigen::Vector3d axis =
        c.cam_from_world.RotationMatrix().transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - axis * axis.transpose();
    A += P;
    b += P * centre;
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
  if (cameras.size() < 2 || lu.rank() < 3) return std::nullopt;
  return Eigen::Vector3d(lu.solve(b));
}

}  // namespace

double PoseTracker::WarmUp() {
  const auto t0 = std::chrono::steady_clock::now();
  const Skeleton& sk = actor_.skeleton;
  // The rest pose (standing), its root moved horizontally to where the
  // cameras look (world z is up, SPEC.md).
  Eigen::VectorXd q = sk.RestPose();
  if (const auto target = WhereCamerasLook(cameras_)) {
    const SkeletonState rest = sk.ForwardKinematics(q);
    const Eigen::Vector3d shift = *target - rest.world_p[0];
    for (int d = 0; d < sk.num_dofs(); ++d) {  // the root's x and y (z: the standing height)
      const Dof& dof = sk.dofs()[d];
      if (dof.joint != 0) continue;
      if (dof.type == DofType::kTx) q(d) = shift.x();
      if (dof.type == DofType::kTy) q(d) = shift.y();
    }
  }
  const SkeletonState state = sk.ForwardKinematics(q);
  TrackerInput in;
  PosedMesh posed;
  actor_.PoseMesh(state, &posed);
  Lighting light;
  for (const Camera& cam : cameras_) {
    RenderTarget target;
    target.Reset(cam.width, cam.height, true, false);
    RenderMesh(cam, actor_.View(posed), light, &target);
    cv::Mat bgr;
    target.color.convertTo(bgr, CV_8UC3, 255.0);
    in.images.push_back(bgr);
    ViewDetections det;
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      const auto uv = cam.Project(DetectedPoint(sk, state, k, nullptr));
      if (!uv || uv->x() < 0 || uv->y() < 0 || uv->x() >= cam.width || uv->y() >= cam.height)
        continue;
      det.uv[k] = *uv;
      det.confidence[k] = 1.0;
    }
    in.detections.push_back(det);
  }
  warming_up_ = true;
  try {
    Track(in);
  } catch (const std::exception& e) {
    GetLogger("tracking")->debug("warm-up frame failed (no harm done): {}", e.what());
  }
  warming_up_ = false;
  Reset();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

PoseTracker::~PoseTracker() = default;

void PoseTracker::Initialize(const Eigen::VectorXd& dofs) {
  if (dofs.size() != actor_.skeleton.num_dofs())
    throw std::invalid_argument("PoseTracker::Initialize: wrong number of DOFs");
  history_ = {dofs};
}

Eigen::VectorXd FitPoseToViews(const Actor& actor, const std::vector<Camera>& cameras,
                               const TrackerOptions& options, const Eigen::VectorXd& start,
                               const Eigen::VectorXd& predicted,
                               const std::vector<std::vector<ImageGaussian>>& image_sog,
                               SogSimilarity similarity,
                               const std::vector<ViewDetections>& detections,
                               const std::vector<double>& w_s, const std::vector<double>& w_d,
                               double* final_cost) {
  ceres::GradientProblem problem(new TrackingObjective(
      actor, cameras, options, predicted, image_sog, similarity, detections, w_s, w_d));
  const auto so = LbfgsSolverOptions(options.iterations);
  ceres::GradientProblemSolver::Summary summary;
  Eigen::VectorXd x = start;
  ceres::Solve(so, problem, x.data(), &summary);
  if (final_cost) *final_cost = summary.final_cost;
  return actor.skeleton.ClampToLimits(x);
}

int PoseTracker::ReinitialiseLimbs(
    const std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints>& triangulated,
    const Eigen::VectorXd& predicted, const std::vector<std::vector<ImageGaussian>>& image_sog,
    SogSimilarity similarity, const std::vector<ViewDetections>& detections,
    const std::vector<double>& w_s, const std::vector<double>& w_d, Eigen::VectorXd* current,
    double* final_cost) {
  using J = CanonicalJoint;
  const TrackerOptions& o = options_;
  const Skeleton& sk = actor_.skeleton;
  const auto usable = [&](J k) {
    const auto& t = triangulated[static_cast<int>(k)];
    return t && t->inliers >= o.limbs.min_inliers;
  };
  // Where the detector's points of the model are (the triangulation's
  // frame; detection_offsets_m) and how far each sits from its joint.
  const SkeletonState state = sk.ForwardKinematics(*current);
  const auto joints = sk.CanonicalPositions(state);
  std::array<Eigen::Vector3d, kNumCanonicalJoints> model, to_joint;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    model[k] = DetectedPoint(sk, state, k, &o.detection_offsets_m);
    to_joint[k] = joints[k] - model[k];
  }
  // F, built (with its per-view image SoG indices) only once a limb is lost:
  // most frames have none.
  std::optional<TrackingObjective> energy;
  const auto cost = [&](const Eigen::VectorXd& q) {
    if (!energy)
      energy.emplace(actor_, cameras_, o, predicted, image_sog, similarity, detections, w_s, w_d);
    double f = 0;
    return energy->Evaluate(q.data(), &f, nullptr) ? f : std::numeric_limits<double>::infinity();
  };
  // A hypothesis against the frame's fit (a minimum of F): compared after
  // refine_iterations of the same fit, so that it is not judged before it
  // has settled onto its own minimum.
  // *f holds q's F on return (0 iterations: q itself).
  std::optional<TrackerOptions> refine;  // copied only when a hypothesis settles
  const auto settle = [&](const Eigen::VectorXd& q, double* f) {
    if (o.limbs.refine_iterations <= 0) {
      *f = cost(q);
      return q;
    }
    if (!refine) {
      refine = o;
      refine->iterations = o.limbs.refine_iterations;
    }
    return FitPoseToViews(actor_, cameras_, *refine, q, predicted, image_sog, similarity,
                          detections, w_s, w_d, f);
  };
  double best_cost = std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd best = *current;
  int resets = 0;
  for (const auto& limb : kLimbJoints) {
    bool lost = false;
    for (J k : limb)
      lost |= usable(k) &&
              (model[static_cast<int>(k)] - triangulated[static_cast<int>(k)]->p_world).norm() >
                  o.limbs.distance_m;
    const int end_view = SingleDetectingView(detections, limb);
    if (!lost && end_view >= 0 && !usable(limb[2]) && o.limbs.ray_samples > 0) {
      // One view: hypotheses along its ray, within reach of the limb's root.
      // The best of them by F, settled, against the fit.
      if (std::isnan(best_cost)) best_cost = cost(best);
      double ray_cost = std::numeric_limits<double>::infinity();
      Eigen::VectorXd ray_best;
      for (const Eigen::VectorXd& q : LimbPosesAlongRay(
               sk, cameras_[end_view], detections[end_view].uv[static_cast<int>(limb[2])], limb,
               best, o.detection_offsets_m, o.limbs.ray_reach, o.limbs.hold_weight,
               o.limbs.ray_samples)) {
        const double f = cost(q);
        if (f < ray_cost) {
          ray_cost = f;
          ray_best = q;
        }
      }
      if (ray_best.size() == 0) continue;
      double f = ray_cost;  // its F, unless it settles
      const Eigen::VectorXd settled =
          o.limbs.refine_iterations > 0 ? settle(ray_best, &f) : ray_best;
      if (f < best_cost) {
        best_cost = f;
        best = settled;
        ++resets;
      }
      continue;
    }
    if (!lost) continue;
    // IK targets: the limb's triangulated joints, everything else held
    // where it is (with any limb already re-initialised in its new place).
    // The triangulated points moved by their offsets (at the current pose)
    // onto the joints the fit targets.
    const auto held = resets > 0 ? sk.CanonicalPositions(sk.ForwardKinematics(best)) : joints;
    CanonicalTargets targets;
    for (int k = 0; k < kNumCanonicalJoints; ++k) targets[k] = {held[k], o.limbs.hold_weight};
    for (J k : limb) {
      const int i = static_cast<int>(k);
      targets[i] =
          usable(k) ? PointTarget{triangulated[i]->p_world + to_joint[i], 1.0} : PointTarget{};
    }
    Eigen::VectorXd rest = best;  // the limb's upper and lower segments at rest
    for (J k : {limb[0], limb[1]}) {
      for (int d : sk.joint(sk.CanonicalIndex(k)).dofs) rest(d) = 0;
    }
    rest = sk.ClampToLimits(rest);
    if (std::isnan(best_cost)) best_cost = cost(best);
    bool improved = false;
    for (const Eigen::VectorXd* start : {&best, &rest}) {
      const SkeletonFitResult fit = FitSkeletonToTargets(sk, targets, *start);
      double c = 0;
      const Eigen::VectorXd settled = settle(fit.dofs, &c);
      if (c < best_cost) {
        best_cost = c;
        best = settled;
        improved = true;
      }
    }
    resets += improved;
  }
  if (resets > 0) {
    *current = FitPoseToViews(actor_, cameras_, o, best, predicted, image_sog, similarity,
                              detections, w_s, w_d, final_cost);
    GetLogger("tracking")
        ->debug("frame {}: {} limbs re-initialised from the triangulation", frame_, resets);
  }
  return resets;
}

TrackerResult PoseTracker::Track(const TrackerInput& in) {
  const TrackerOptions& o = options_;
  const int V = static_cast<int>(cameras_.size());
  TrackerResult result;
  ++frame_;
  if (!initialised()) {
    if (static_cast<int>(in.detections.size()) != V)
      throw std::runtime_error("tracker: no track and no detections to start from");
    int n = 0;
    const CanonicalTargets targets =
        TriangulatedTargets(TriangulateFrame(cameras_, in.detections, o.triangulation), 0, &n);
    if (n < 8) {
      throw std::runtime_error(
          fmt::format("tracker: only {} joints triangulated, cannot start the track", n));
    }
    const SkeletonFitResult fit = FitSkeletonFromScratch(actor_.skeleton, targets);
    GetLogger("tracking")
        ->log(warming_up_ ? spdlog::level::debug : spdlog::level::info,
              "track started from {} triangulated joints (fit RMS {:.1f} mm)", n, 1000 * fit.rms_m);
    history_ = {fit.dofs};
    result.initialised_now = true;
  }
  const Eigen::VectorXd& p1 = history_.back();
  const Eigen::VectorXd& p2 = history_.size() >= 2 ? history_[history_.size() - 2] : p1;
  Eigen::VectorXd predicted = history_.size() >= 2 ? PredictPose(p1, p2) : p1;
  // The DOFs of limbs that fewer than 2 views detect (elbow/knee or
  // wrist/ankle): nothing this frame places them in 3D but the labels.
  std::vector<bool> unobserved(actor_.skeleton.num_dofs(), false);
  bool any_unobserved = false;
  if (o.method != TrackingMethod::kBt && static_cast<int>(in.detections.size()) == V) {
    using J = CanonicalJoint;
    for (const auto& limb : kLimbJoints) {
      int views = V;  // the fewest views detecting one of the limb's moving joints
      for (J k : {limb[1], limb[2]}) {
        int n = 0;
        for (const ViewDetections& d : in.detections) n += d.confidence[static_cast<int>(k)] > 0;
        views = std::min(views, n);
      }
      if (views >= 2) continue;
      any_unobserved = true;
      for (J k : limb) {
        for (int d : actor_.skeleton.joint(actor_.skeleton.CanonicalIndex(k)).dofs)
          unobserved[d] = true;
      }
    }
  }
  if (any_unobserved && history_.size() >= 2) {
    // Such a limb keeps only part of its velocity: nothing this frame can
    // correct an extrapolation that runs away.
    for (int d = 0; d < predicted.size(); ++d) {
      if (unobserved[d]) predicted(d) = p1(d) + o.unobserved_velocity_gain * (p1(d) - p2(d));
    }
  }
  const Eigen::VectorXd velocity = p1 - p2;
  Eigen::VectorXd current = actor_.skeleton.ClampToLimits(predicted);
  const bool full = o.method == TrackingMethod::kFull;
  const bool use_det = o.method != TrackingMethod::kBt;
  if (!full && o.learn_colors && !colors_learned_ && !in.images.empty()) {
    // From the first frame that shows the actor in at least one view.
    const int n = LearnSogColors(p1, cameras_, in.images, &actor_, o.colors);
    colors_learned_ = n > 0;
    if (colors_learned_) {
      GetLogger("tracking")
          ->info("model colours taken from frame {} for {} of {} Gaussians", frame_, n,
                 actor_.sog.size());
    }
  }
  std::vector<ViewDetections> detections = in.detections;
  detections.resize(V);
  if (use_det && o.left_right.enabled && !result.initialised_now) {
    // Each view's left/right assignment against the prediction's projection.
    const SkeletonState state = actor_.skeleton.ForwardKinematics(current);
    std::array<Eigen::Vector3d, kNumCanonicalJoints> p_world;
    for (int k = 0; k < kNumCanonicalJoints; ++k)
      p_world[k] = DetectedPoint(actor_.skeleton, state, k, &o.detection_offsets_m);
    for (int v = 0; v < V; ++v) {
      if (detections[v].empty()) continue;
      std::array<Eigen::Vector2d, kNumCanonicalJoints> uv;
      std::array<bool, kNumCanonicalJoints> valid{};
      for (int k = 0; k < kNumCanonicalJoints; ++k) {
        if (const auto p = cameras_[v].Project(p_world[k])) {
          uv[k] = *p;
          valid[k] = true;
        }
      }
      if (ResolveLeftRight(uv, valid, o.left_right, &detections[v]) != kNoSwap)
        ++result.left_right_swaps;
    }
  }
  // The frame's robust triangulation (after the left/right step): the
  // consensus below, the limb hypotheses and the recovery after the fit.
  std::optional<std::array<std::optional<TriangulatedJoint>, kNumCanonicalJoints>> triangulated;
  if (use_det && (o.consensus.enabled || o.limbs.enabled || o.recovery.enabled))
    triangulated = TriangulateFrame(cameras_, detections, o.triangulation);
  if (use_det && o.consensus.enabled) {
    result.consensus = ApplyDetectionConsensus(cameras_, *triangulated, o.triangulation.inlier_px,
                                               o.consensus, &detections);
  }
  std::vector<double> w_s(V, 0.0), w_d(V, 0.0);
  std::vector<std::vector<ImageGaussian>> image_sog(V);
  result.quality.resize(V);
  result.reliability.assign(V, 1.0);
  result.labels.resize(V);
  result.visibility.assign(V, ActorVisibility::kNoImage);
  const int rounds = full ? o.rounds : 1;
  const int views_with_detections =
      use_det ? static_cast<int>(std::count_if(detections.begin(), detections.end(),
                                               [](const ViewDetections& d) { return !d.empty(); }))
              : 0;
  const bool any_detection = views_with_detections > 0;
  // The prediction is fitted to detections that can place it in 3D.
  const bool guided = full && use_det && o.detection_guided_prior && views_with_detections >= 2;
  if (full && use_det && o.detection_guided_prior && any_detection) {
    // Move the prediction onto this frame's detections before the first
    // segmentation, so its prior follows the detected limbs rather than
    // the extrapolated ones (an undetected limb keeps its prediction).
    const auto t_guide = std::chrono::steady_clock::now();
    const std::vector<std::vector<ImageGaussian>> no_sog(V);
    const std::vector<double> no_w_s(V, 0.0), w_d0(V, o.detection_weight);
    TrackerOptions guide = o;
    if (o.guide_iterations > 0) guide.iterations = o.guide_iterations;
    current = FitPoseToViews(actor_, cameras_, guide, current, predicted, no_sog,
                             SogSimilarity::kLabel, detections, no_w_s, w_d0);
    result.ms_optimisation += MsSince(t_guide);
  }
  for (int round = 0; round < rounds; ++round) {
    std::vector<double> seg_ms(V, 0), sog_ms(V, 0);
    std::vector<std::array<double, 3>> solved(V, {0, 0, 0});  // roi, open, cut pixels
    // Labels alone carry the pose: the exact cut (TrackerOptions).
    const bool exact_cut = full && views_with_detections < 2 && o.exact_cut_without_detections;
    // The prior's poses, drawn and skinned once for every view.
    PosePriorOptions po = o.prior;
    if (full && views_with_detections < 2 && o.prior_samples_without_detections > 0) {
      po.samples = o.prior_samples_without_detections;
      po.antithetic = false;
    }
    Eigen::VectorXd prior_velocity = round == 0 ? velocity : Eigen::VectorXd();
    if (round == 0 && guided) {  // guided implies full
      po.motion_gain = o.guided_motion_gain;
      if (any_unobserved && o.unobserved_motion_gain > 0) {
        // The guide fit placed the detected limbs, not these: their prior
        // keeps the spread of their motion (PosePriorOptions' gain per DOF
        // through the velocity it multiplies).
        po.motion_gain = o.unobserved_motion_gain;
        for (int d = 0; d < prior_velocity.size(); ++d) {
          if (!unobserved[d]) prior_velocity(d) *= o.guided_motion_gain / o.unobserved_motion_gain;
        }
      }
    }
    if (full && round == 0) result.prior_samples = po.samples;
    if (full && round == 0)
      result.cut_levels = exact_cut ? 0 : o.segmenter.graph_cut.coarse_levels;
    if (round > 0) {
      po.rotation_sigma_deg = o.refined_prior_sigma_deg;
      po.motion_gain = 0;
    }
    // The prior's poses; skinned only when the views are segmented here.
    PriorSamples samples;
    double ms_samples = 0;
    if (full) {
      const auto t0 = std::chrono::steady_clock::now();
      samples.poses = DrawPriorPoses(actor_, current, prior_velocity, po, frame_ * 7 + round);
      if (in.segmentation == nullptr) samples = PriorSamplesFromPoses(actor_, samples.poses, po);
      ms_samples = MsSince(t0);
    }
    // The views' segmentation (full): here from the images, or from where
    // the images are (TrackerInput::segmentation).
    std::vector<ViewSegment> segs;
    if (full) {
      SegmentationRequest req;
      req.epoch = epoch_;
      req.frame = frame_;
      req.round = round;
      req.sample_dofs = samples.poses;
      req.prior = po;
      req.coarse_levels = exact_cut ? 0 : o.segmenter.graph_cut.coarse_levels;
      if (in.segmentation != nullptr) {
        in.segmentation->Segment(req, &segs);
      } else {
        local_->Segment(req, samples, in.images, &segs);
      }
      segs.resize(V);
    }
    // Whether view v has an image this round: segmented (full), or given.
    auto has_image = [&](int v) {
      return full ? segs[v].has_image
                  : v < static_cast<int>(in.images.size()) && !in.images[v].empty();
    };
    auto segment_view = [&](int v) {
      image_sog[v].clear();
      if (!has_image(v)) {
        result.visibility[v] = ActorVisibility::kNoImage;
        return;
      }
      const Camera& cam = cameras_[v];
      cv::Rect unclipped;
      const cv::Rect box = ProjectedBox(actor_, current, cam, o.roi_margin_px, &unclipped);
      ActorVisibility visibility = Visibility(unclipped, box);
      const auto t1 = std::chrono::steady_clock::now();
      if (full) {
        ViewSegment& seg = segs[v];
        // The solved region is empty exactly when the prior has no foreground.
        if (seg.roi.area() == 0) {
          visibility = ActorVisibility::kOutOfView;  // no sample reaches the image
        } else if (visibility == ActorVisibility::kOutOfView) {
          visibility = ActorVisibility::kClipped;  // only the prior's spread reaches it
        }
        if (round == 0) result.quality[v] = seg.quality;
        solved[v] = {static_cast<double>(seg.roi.area()), static_cast<double>(seg.open_pixels),
                     static_cast<double>(seg.free_pixels)};
        result.labels[v] = seg.labels;
        seg_ms[v] = seg.ms;
        if (box.area() > 0) image_sog[v] = BuildLabelSog(seg.labels, box, o.image_sog);
      } else if (box.area() > 0) {
        image_sog[v] = BuildColorSog(in.images[v], box, o.image_sog);
      }
      result.visibility[v] = visibility;
      sog_ms[v] = MsSince(t1);
    };
    // The label (or colour) SoGs of the views in parallel.
    tbb::parallel_for(0, V, [&](int v) { segment_view(v); });
    result.ms_segmentation += ms_samples;
    for (int v = 0; v < V; ++v) {
      result.ms_segmentation += seg_ms[v];
      result.ms_image_sog += sog_ms[v];
      result.roi_pixels += solved[v][0];
      result.open_pixels += solved[v][1];
      result.cut_pixels += solved[v][2];
    }
    // Weights: the adaptive scheme on round 1's quality signals.
    if (round == 0) {
      for (int v = 0; v < V; ++v) {
        double r = has_image(v) ? 1.0 : 0.0;
        if (full && has_image(v) && o.adaptive.enabled) {
          // Reliability: the share of the foreground whose label changed
          // since the previous frame, and the drop of the agreement with the
          // prior below this view's usual level (a running mean).
          const SegmentationQuality& q = result.quality[v];
          double changed = 0, previous = 0;
          if (previous_area_[v].size() == q.area.size()) {
            for (size_t l = 1; l < q.area.size(); ++l) {
              changed += std::abs(q.area[l] - previous_area_[v][l]);
              previous += previous_area_[v][l];
            }
          }
          previous_area_[v] = q.area;
          const double change = previous > 0 ? changed / previous : 0.0;
          // Both signals relative to the view's usual level (running means):
          // label noise and a blurred prior are normal, jumps are not.
          if (usual_iou_[v] < 0) {
            usual_iou_[v] = q.prior_iou;
            usual_change_[v] = change;
          }
          const double drop = std::max(0.0, usual_iou_[v] - q.prior_iou);
          const double jump = std::max(0.0, change - usual_change_[v]);
          usual_iou_[v] += o.adaptive.usual_rate * (q.prior_iou - usual_iou_[v]);
          usual_change_[v] += o.adaptive.usual_rate * (change - usual_change_[v]);
          r = std::clamp(
              1.0 - drop / o.adaptive.iou_drop_scale - jump / o.adaptive.area_change_scale, 0.0,
              1.0);
          result.reliability[v] = r;
          const double rate = r < w_s_[v] ? o.adaptive.drop_rate : o.adaptive.recover_rate;
          w_s_[v] = std::max(o.adaptive.min_weight, w_s_[v] + rate * (r - w_s_[v]));
        } else {
          w_s_[v] = r;
        }
        w_s[v] = (full ? o.label_sog_weight : o.sog_weight) * w_s_[v];
        w_d[v] =
            use_det ? o.detection_weight * (full && o.adaptive.enabled
                                                ? 1.0 + o.adaptive.detection_boost * (1.0 - w_s_[v])
                                                : 1.0)
                    : 0.0;
      }
    }
    const auto t2 = std::chrono::steady_clock::now();
    const Eigen::VectorXd prior_centre = current;
    current = FitPoseToViews(actor_, cameras_, o, current, predicted, image_sog,
                             full ? SogSimilarity::kLabel : SogSimilarity::kColor, detections, w_s,
                             w_d, &result.final_cost);
    result.ms_optimisation += MsSince(t2);
    ++result.rounds;
    if (round + 1 < rounds && o.next_round_min_shift_m > 0) {
      // Another round re-segments around the refined pose: worth it only
      // when the fit moved the body away from where this round's prior was.
      const auto before =
          actor_.skeleton.CanonicalPositions(actor_.skeleton.ForwardKinematics(prior_centre));
      const auto after =
          actor_.skeleton.CanonicalPositions(actor_.skeleton.ForwardKinematics(current));
      double shift = 0;
      for (int k = 0; k < kNumCanonicalJoints; ++k)
        shift = std::max(shift, (after[k] - before[k]).norm());
      if (shift < o.next_round_min_shift_m) break;
    }
  }
  if (use_det && o.limbs.enabled) {
    result.limb_resets = ReinitialiseLimbs(*triangulated, predicted, image_sog,
                                           full ? SogSimilarity::kLabel : SogSimilarity::kColor,
                                           detections, w_s, w_d, &current, &result.final_cost);
  }
  if (use_det && o.recovery.enabled) {
    // Disagreement with the robust triangulation of this frame's detections.
    const auto& tri = *triangulated;
    const auto model =
        actor_.skeleton.CanonicalPositions(actor_.skeleton.ForwardKinematics(current));
    int usable = 0, bad = 0;
    const CanonicalTargets targets = TriangulatedTargets(tri, o.recovery.min_views, &usable);
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      if (targets[k].weight > 0)
        bad += (model[k] - targets[k].p_world).norm() > o.recovery.distance_m;
    }
    disagreement_frames_ = bad > 0 ? disagreement_frames_ + 1 : 0;
    if (disagreement_frames_ >= o.recovery.frames && usable >= 8) {
      const SkeletonFitResult fit = bad >= o.recovery.restart_joints
                                        ? FitSkeletonFromScratch(actor_.skeleton, targets)
                                        : FitSkeletonToTargets(actor_.skeleton, targets, current);
      const auto t3 = std::chrono::steady_clock::now();
      current = FitPoseToViews(actor_, cameras_, o, fit.dofs, fit.dofs, image_sog,
                               full ? SogSimilarity::kLabel : SogSimilarity::kColor, detections,
                               w_s, w_d, &result.final_cost);
      result.ms_optimisation += MsSince(t3);
      result.recovered_joints = bad;
      GetLogger("tracking")
          ->debug("frame {}: {} joints disagreed with the triangulation for {} frames: re-fitted",
                  frame_, bad, disagreement_frames_);
      disagreement_frames_ = 0;
      // The jump is a correction, not motion: restart the velocity.
      history_.clear();
    }
  }
  result.w_s = w_s;
  result.w_d = w_d;
  result.dofs = current;
  history_.push_back(current);
  if (history_.size() > 2) history_.erase(history_.begin());
  return result;
}

}  // namespace stagecap
