#include "tracking/tracker.h"

#include <algorithm>
#include <map>
#include <random>

#include <catch2/catch.hpp>

#include "body/render.h"
#include "core/camera_ring.h"

namespace stagecap {
namespace {

// The default actor as the tracker uses it: SoG refined against the mesh.
const Actor& TestActor() {
  static const Actor actor = [] {
    Actor a = BuildDefaultActor();
    REQUIRE(RefineActorSogForTracking(&a));
    return a;
  }();
  return actor;
}

std::vector<Camera> Ring() {
  CameraRingOptions o;
  o.num_cameras = 4;
  o.look_at_world = {0, 0, 0.95};
  o.radius_m = 3.6;
  o.horizontal_fov_deg = 62;
  o.distortion = {-0.08, 0.01, 0, 0, 0};
  return MakeCameraRing(o);
}

Eigen::VectorXd TestPose(const Skeleton& sk) {
  Eigen::VectorXd q = sk.RestPose();
  auto set = [&](const char* joint, int k, double v) {
    q(sk.joint(sk.JointIndex(joint)).dofs[k]) = v;
  };
  set("l_shoulder", 0, -1.1);
  set("r_shoulder", 0, 0.9);
  set("l_elbow", 0, 0.6);
  set("r_elbow", 0, 0.3);
  set("l_hip", 0, 0.3);
  set("r_knee", 0, 0.4);
  return sk.ClampToLimits(q);
}

double MeanJointError(const Skeleton& sk, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const auto pa = sk.CanonicalPositions(sk.ForwardKinematics(a));
  const auto pb = sk.CanonicalPositions(sk.ForwardKinematics(b));
  double sum = 0;
  for (int k = 0; k < kNumCanonicalJoints; ++k) sum += (pa[k] - pb[k]).norm();
  return sum / kNumCanonicalJoints;
}

// On clean labels (rendered from the actor's mesh) the SoG term alone (no
// detections, no temporal term) brings a perturbed pose back to the truth:
// within 1 cm mean joint error with the refined SoG and the soft clamp
// (measured 0.59-0.61 cm from 4.4-7.2 cm). The geometric SoG of
// FitSogToMesh with the hard clamp stops 2.4-2.8 cm off: its optimum is
// not at the mesh's pose (E(optimum) > E(truth)) and the clamps saturate.
TEST_CASE("SoG fit on clean labels recovers a perturbed pose within 1 cm") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  const Eigen::VectorXd truth = TestPose(sk);
  PosedMesh posed;
  actor.PoseMesh(sk.ForwardKinematics(truth), &posed);
  std::vector<std::vector<ImageGaussian>> sog(cams.size());
  for (size_t v = 0; v < cams.size(); ++v) {
    RenderTarget t;
    t.Reset(cams[v].width, cams[v].height, false, true);
    RenderMesh(cams[v], actor.View(posed), Lighting{}, &t);
    sog[v] = BuildLabelSog(t.labels, cv::Rect(0, 0, cams[v].width, cams[v].height));
  }
  TrackerOptions o;
  o.iterations = 150;
  o.smooth_weight = 0;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n01(0, 1);
  const std::vector<double> w_s(cams.size(), 1.0), w_d(cams.size(), 0.0);
  std::vector<Eigen::VectorXd> starts;
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd start = truth;
    for (int d = 0; d < sk.num_dofs(); ++d) {
      start(d) += sk.dofs()[d].type == DofType::kRotation ? 0.04 * n01(rng) : 0.02 * n01(rng);
    }
    starts.push_back(sk.ClampToLimits(start));
  }
  for (size_t trial = 0; trial < starts.size(); ++trial) {
    const double before = MeanJointError(sk, starts[trial], truth);
    const Eigen::VectorXd fit = FitPoseToViews(actor, cams, o, starts[trial], starts[trial], sog,
                                               SogSimilarity::kLabel, {}, w_s, w_d);
    const double after = MeanJointError(sk, fit, truth);
    INFO("trial " << trial << ": mean joint error " << before << " m -> " << after << " m");
    CHECK(before > 0.02);
    CHECK(after < 0.01);
  }
  // What the refinement and the soft clamp buy: the geometric SoG with the
  // hard clamp, from the first start.
  Actor geometric = actor;
  geometric.sog = BuildDefaultActor().sog;
  TrackerOptions hard = o;
  hard.sog.clamp_softness = 0;
  const Eigen::VectorXd fit = FitPoseToViews(geometric, cams, hard, starts[0], starts[0], sog,
                                             SogSimilarity::kLabel, {}, w_s, w_d);
  const double geometric_error = MeanJointError(sk, fit, truth);
  INFO("geometric SoG, hard clamp: " << geometric_error << " m");
  CHECK(geometric_error > 0.02);
}

// With exact detections only (no images) the fit converges onto them.
TEST_CASE("detection-only fit converges onto exact 2D joints") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  const Eigen::VectorXd truth = TestPose(sk);
  const auto joints = sk.CanonicalPositions(sk.ForwardKinematics(truth));
  std::vector<ViewDetections> det(cams.size());
  for (size_t v = 0; v < cams.size(); ++v) {
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      det[v].uv[k] = *cams[v].Project(joints[k]);
      det[v].confidence[k] = 1;
    }
  }
  TrackerOptions o;
  o.iterations = 150;
  o.smooth_weight = 0;
  Eigen::VectorXd start = truth;
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n01(0, 0.05);
  for (int d = 0; d < sk.num_dofs(); ++d) start(d) += n01(rng);
  const Eigen::VectorXd fit =
      FitPoseToViews(actor, cams, o, sk.ClampToLimits(start), start, {}, SogSimilarity::kLabel, det,
                     std::vector<double>(cams.size(), 0.0), std::vector<double>(cams.size(), 1.0));
  CHECK(MeanJointError(sk, fit, truth) < 0.005);
}

// An arm locked far from its detections (beyond the robust loss' reach): the
// tracker notices the disagreement with the triangulated detections and
// re-fits after RecoveryOptions::frames frames; without recovery it stays.
TEST_CASE("a limb stuck far from the detections is recovered from the triangulation") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  const Eigen::VectorXd truth = TestPose(sk);
  const auto joints = sk.CanonicalPositions(sk.ForwardKinematics(truth));
  TrackerInput in;
  in.images.resize(cams.size());  // detections only
  in.detections.resize(cams.size());
  for (size_t v = 0; v < cams.size(); ++v) {
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      in.detections[v].uv[k] = *cams[v].Project(joints[k]);
      in.detections[v].confidence[k] = 1;
    }
  }
  Eigen::VectorXd stuck = truth;
  stuck(sk.joint(sk.JointIndex("r_shoulder")).dofs[0]) -= 1.6;  // the arm swung far away
  stuck = sk.ClampToLimits(stuck);
  const int wrist = sk.CanonicalIndex(CanonicalJoint::kRWrist);
  auto wrist_error = [&](const Eigen::VectorXd& q) {
    return (sk.ForwardKinematics(q).world_p[wrist] - sk.ForwardKinematics(truth).world_p[wrist])
        .norm();
  };
  REQUIRE(wrist_error(stuck) > 0.3);
  // Recovery alone (its 3-frame rule), none of the three, the detection
  // consensus alone (its wider kernel for detections 4 views confirm pulls
  // the arm back within the fit: a 1 m swing is far past the 8 px kernel),
  // and the limb hypotheses alone (the arm re-fitted to its triangulated
  // joints in the first frame, kept because the energy is lower).
  struct Config {
    bool recovery, consensus, limbs;
  };
  for (const Config& c : {Config{false, false, false}, Config{true, false, false},
                          Config{false, true, false}, Config{false, false, true}}) {
    TrackerOptions o;
    o.method = TrackingMethod::kBtDet;
    o.recovery.enabled = c.recovery;
    o.consensus.enabled = c.consensus;
    o.limbs.enabled = c.limbs;
    PoseTracker tracker(actor, cams, o);
    tracker.Initialize(stuck);
    int recovered_at = -1, limb_reset_at = -1;
    Eigen::VectorXd q;
    for (int f = 0; f < 6; ++f) {
      const TrackerResult r = tracker.Track(in);
      q = r.dofs;
      if (r.recovered_joints > 0 && recovered_at < 0) recovered_at = f;
      if (r.limb_resets > 0 && limb_reset_at < 0) limb_reset_at = f;
      if (c.consensus)
        CHECK(r.consensus.confirmed == 4 * static_cast<int>(CanonicalJoint::kLHip));  // upper body
    }
    INFO("recovery " << c.recovery << ", consensus " << c.consensus << ", limbs " << c.limbs
                     << ": wrist error " << wrist_error(q) << " m, recovered at frame "
                     << recovered_at << ", limb re-initialised at frame " << limb_reset_at);
    CHECK(recovered_at == (c.recovery ? o.recovery.frames - 1 : -1));
    CHECK(limb_reset_at == (c.limbs ? 0 : -1));
    if (c.recovery || c.consensus || c.limbs) {
      CHECK(wrist_error(q) < 0.01);
    } else {
      CHECK(wrist_error(q) > 0.1);
    }
  }
}

// Exact detections of `q` in every view.
std::vector<ViewDetections> ExactDetections(const Skeleton& sk, const std::vector<Camera>& cams,
                                            const Eigen::VectorXd& q) {
  std::vector<ViewDetections> d(cams.size());
  const auto joints = sk.CanonicalPositions(sk.ForwardKinematics(q));
  for (size_t v = 0; v < cams.size(); ++v) {
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      const auto uv = cams[v].Project(joints[k]);
      if (!uv) continue;
      d[v].uv[k] = *uv;
      d[v].confidence[k] = 1;
    }
  }
  return d;
}

TEST_CASE("hypotheses along one view's ray put the limb's end on the ray, within reach") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  const std::array<CanonicalJoint, 4> limb = {CanonicalJoint::kLShoulder, CanonicalJoint::kLElbow,
                                              CanonicalJoint::kLWrist, CanonicalJoint::kLWrist};
  const int shoulder = static_cast<int>(CanonicalJoint::kLShoulder);
  const int elbow = static_cast<int>(CanonicalJoint::kLElbow);
  const int wrist = static_cast<int>(CanonicalJoint::kLWrist);
  // The truth has the left arm swung forward; the base pose has it at the side.
  const Eigen::VectorXd base = TestPose(sk);
  Eigen::VectorXd truth = base;
  truth(sk.joint(sk.JointIndex("l_shoulder")).dofs[1]) += 0.8;
  truth(sk.joint(sk.JointIndex("l_elbow")).dofs[0]) += 0.5;
  truth = sk.ClampToLimits(truth);
  const auto at_truth = sk.CanonicalPositions(sk.ForwardKinematics(truth));
  const auto at_base = sk.CanonicalPositions(sk.ForwardKinematics(base));
  const double length =
      (at_base[elbow] - at_base[shoulder]).norm() + (at_base[wrist] - at_base[elbow]).norm();
  REQUIRE((at_truth[wrist] - at_base[wrist]).norm() > 0.15);
  const DetectorJointOffsets none = ZeroDetectorOffsets();
  for (int v = 0; v < static_cast<int>(cams.size()); ++v) {
    const auto uv = cams[v].Project(at_truth[wrist]);
    REQUIRE(uv);
    const auto poses = LimbPosesAlongRay(sk, cams[v], *uv, limb, base, none, 0.98, 4.0, 9);
    REQUIRE(poses.size() == 9);
    double nearest = 1e9, first_depth = 0, last_depth = 0;
    for (size_t i = 0; i < poses.size(); ++i) {
      const auto p = sk.CanonicalPositions(sk.ForwardKinematics(poses[i]));
      // On the ray: it projects onto the detection; within reach of the shoulder.
      const auto uv_i = cams[v].Project(p[wrist]);
      REQUIRE(uv_i);
      CHECK((*uv_i - *uv).norm() < 3.0);
      CHECK((p[wrist] - p[shoulder]).norm() < length);
      // The rest of the body held.
      CHECK((p[static_cast<int>(CanonicalJoint::kRWrist)] -
             at_base[static_cast<int>(CanonicalJoint::kRWrist)])
                .norm() < 0.01);
      nearest = std::min(nearest, (p[wrist] - at_truth[wrist]).norm());
      const double depth = (p[wrist] - cams[v].CenterWorld()).norm();
      if (i == 0) first_depth = depth;
      last_depth = depth;
    }
    INFO("view " << v << ": nearest hypothesis " << nearest << " m from the true wrist");
    // 9 points over the ray's chord through the reach sphere (up to 2 x 0.98
    // x the arm's length): one lies within half a spacing of the truth.
    CHECK(last_depth - first_depth > 0.3);
    CHECK(nearest < 0.5 * 2 * length / 8 + 0.02);
  }
  // A pixel whose ray passes nowhere near the arm: no hypotheses.
  const auto far = cams[0].Project(at_base[wrist] + Eigen::Vector3d(0, 0, 2.5));
  REQUIRE(far);
  CHECK(LimbPosesAlongRay(sk, cams[0], *far, limb, base, none, 0.98, 4.0, 9).empty());
  CHECK(LimbPosesAlongRay(sk, cams[0], *cams[0].Project(at_truth[wrist]), limb, base, none, 0.98,
                          4.0, 0)
            .empty());
}

TEST_CASE("a limb only one view detects keeps part of its velocity, not all of it") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  // Two frames with the right arm swinging, then a third in which only view
  // 0 detects the right elbow and wrist (the arm held where it was).
  const Eigen::VectorXd a = TestPose(sk);
  Eigen::VectorXd b = a;
  b(sk.joint(sk.JointIndex("r_shoulder")).dofs[0]) += 0.4;
  const int elbow = static_cast<int>(CanonicalJoint::kRElbow);
  const int wrist = static_cast<int>(CanonicalJoint::kRWrist);
  std::vector<ViewDetections> third = ExactDetections(sk, cams, b);
  for (size_t v = 1; v < cams.size(); ++v)
    third[v].confidence[elbow] = third[v].confidence[wrist] = 0;
  const auto wrist_at = [&](const Eigen::VectorXd& q) {
    return sk.CanonicalPositions(sk.ForwardKinematics(q))[wrist];
  };
  // gain -> how far the wrist moved from the second frame's to the third's
  std::map<double, double> error;
  for (double gain : {1.0, 0.0}) {
    TrackerOptions o;
    o.method = TrackingMethod::kBtDet;
    o.unobserved_velocity_gain = gain;
    PoseTracker tracker(actor, cams, o);
    tracker.Initialize(a);
    TrackerInput in;
    in.images.resize(cams.size());
    in.detections = ExactDetections(sk, cams, a);
    tracker.Track(in);
    in.detections = ExactDetections(sk, cams, b);
    const Eigen::Vector3d second = wrist_at(tracker.Track(in).dofs);
    in.detections = third;
    error[gain] = (wrist_at(tracker.Track(in).dofs) - second).norm();
  }
  INFO("wrist moved " << error[1.0] << " m at constant velocity, " << error[0.0] << " m held");
  // One view pins the wrist to its ray only, the weak smooth term leaves it
  // free along it: constant velocity carries it on (10 cm here), the held
  // prediction starts it where it was (it drifts 4-5 cm).
  CHECK(error[0.0] < 0.6 * error[1.0]);
}

// Colour images of the actor at `q` over a noisy grey background (CV_8UC3),
// and per view whether its label map touches the image border.
std::vector<cv::Mat> RenderViews(const Actor& actor, const std::vector<Camera>& cams,
                                 const Eigen::VectorXd* q, std::vector<bool>* touches_border) {
  std::vector<cv::Mat> images;
  if (touches_border) touches_border->assign(cams.size(), false);
  PosedMesh posed;
  if (q) actor.PoseMesh(actor.skeleton.ForwardKinematics(*q), &posed);
  cv::RNG rng(7);
  for (size_t v = 0; v < cams.size(); ++v) {
    cv::Mat image(cams[v].height, cams[v].width, CV_8UC3);
    rng.fill(image, cv::RNG::NORMAL, cv::Scalar::all(110), cv::Scalar::all(12));
    if (q) {
      RenderTarget t;
      t.Reset(cams[v].width, cams[v].height, true, true);
      RenderMesh(cams[v], actor.View(posed), Lighting{}, &t);
      cv::Mat colour;
      t.color.convertTo(colour, CV_8UC3, 255);
      colour.copyTo(image, t.labels > 0);
      if (touches_border) {
        const cv::Mat fg = t.labels > 0;
        const int W = fg.cols, H = fg.rows;
        (*touches_border)[v] = cv::countNonZero(fg.row(0)) + cv::countNonZero(fg.row(H - 1)) +
                                   cv::countNonZero(fg.col(0)) + cv::countNonZero(fg.col(W - 1)) >
                               0;
      }
    }
    images.push_back(image);
  }
  return images;
}

bool AllFinite(const Eigen::VectorXd& q) { return q.allFinite(); }

// The actor partly outside one view: that view is reported clipped, the
// others in view, and the track holds (the visible part is segmented).
TEST_CASE("full tracking with the actor leaving one view's image: clipped, and the track holds") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  Eigen::VectorXd truth = TestPose(sk);
  // Sideways, so the actor crosses the border of the views that face it.
  int tx = -1;
  for (int d = 0; d < sk.num_dofs(); ++d) {
    if (sk.dofs()[d].type == DofType::kTx && tx < 0) tx = d;
  }
  REQUIRE(tx >= 0);
  truth(tx) += 1.75;
  std::vector<bool> border;
  TrackerInput in;
  in.images = RenderViews(actor, cams, &truth, &border);
  const int clipped_views = static_cast<int>(std::count(border.begin(), border.end(), true));
  REQUIRE(clipped_views >= 1);
  REQUIRE(clipped_views < static_cast<int>(cams.size()));
  TrackerOptions o;
  o.method = TrackingMethod::kFull;
  PoseTracker tracker(actor, cams, o);
  tracker.Initialize(truth);
  TrackerResult r;
  for (int f = 0; f < 3; ++f) r = tracker.Track(in);
  REQUIRE(AllFinite(r.dofs));
  for (size_t v = 0; v < cams.size(); ++v) {
    INFO("view " << v << ": " << ActorVisibilityName(r.visibility[v]));
    CHECK(r.visibility[v] == (border[v] ? ActorVisibility::kClipped : ActorVisibility::kInView));
  }
  const double error = MeanJointError(sk, r.dofs, truth);
  INFO("mean joint error " << error << " m");
  CHECK(error < 0.03);
  // No detections: the prior falls back to its independent draws.
  CHECK(r.prior_samples == o.prior_samples_without_detections);
  CHECK(r.cut_levels == 0);  // and the cut is the exact one
  // Exact detections in every view: the prior's own (fewer) samples.
  in.detections.resize(cams.size());
  const auto joints = sk.CanonicalPositions(sk.ForwardKinematics(truth));
  for (size_t v = 0; v < cams.size(); ++v) {
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      const auto uv = cams[v].Project(joints[k]);
      if (!uv) continue;
      in.detections[v].uv[k] = *uv;
      in.detections[v].confidence[k] = 1;
    }
  }
  r = tracker.Track(in);
  CHECK(r.prior_samples == o.prior.samples);
  CHECK(o.prior.samples < o.prior_samples_without_detections);
  CHECK(r.cut_levels == o.segmenter.graph_cut.coarse_levels);
  CHECK(r.cut_levels > 0);  // the banded cut
  CHECK(MeanJointError(sk, r.dofs, truth) < 0.03);
}

// The actor absent from every image (the track is where it was) and one
// camera down: the missing image is reported and the poses stay finite
// (without detections nothing anchors the track: the labelled background
// moves it 0.16, 0.45, 0.95 m in three frames; the pipeline re-initialises
// from detections); a track far outside every view (40 m up, behind every
// camera's image plane) is reported out of view in each and stays put.
TEST_CASE("full tracking with the actor in no view: reported per view, finite poses, no stall") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  const Eigen::VectorXd truth = TestPose(sk);
  TrackerOptions o;
  o.method = TrackingMethod::kFull;
  {
    TrackerInput in;
    in.images = RenderViews(actor, cams, nullptr, nullptr);  // background only
    in.images[2] = cv::Mat();                                // and one camera down
    PoseTracker tracker(actor, cams, o);
    tracker.Initialize(truth);
    for (int f = 0; f < 4; ++f) {
      const TrackerResult r = tracker.Track(in);
      REQUIRE(AllFinite(r.dofs));
      for (size_t v = 0; v < cams.size(); ++v) {
        INFO("frame " << f << " view " << v << ": " << ActorVisibilityName(r.visibility[v]));
        if (v == 2) {
          CHECK(r.visibility[v] == ActorVisibility::kNoImage);
        } else {  // where the (drifting) model is
          CHECK(r.visibility[v] != ActorVisibility::kNoImage);
        }
      }
    }
  }
  {
    Eigen::VectorXd away = truth;
    for (int d = 0; d < sk.num_dofs(); ++d) {
      if (sk.dofs()[d].type == DofType::kTz) away(d) += 40;  // 40 m up: above every view
    }
    TrackerInput in;
    in.images = RenderViews(actor, cams, &truth, nullptr);  // the actor is where it was
    PoseTracker tracker(actor, cams, o);
    tracker.Initialize(away);
    for (int f = 0; f < 3; ++f) {
      const TrackerResult r = tracker.Track(in);
      REQUIRE(AllFinite(r.dofs));
      for (size_t v = 0; v < cams.size(); ++v) {
        INFO("frame " << f << " view " << v << ": " << ActorVisibilityName(r.visibility[v]));
        CHECK(r.visibility[v] == ActorVisibility::kOutOfView);
      }
      CHECK(MeanJointError(sk, r.dofs, away) < 0.05);  // nothing pulls it: it stays
    }
  }
}

// WarmUp and Reset leave nothing of the frames they saw: a warmed-up
// tracker, and one reset after tracking, start the track from the
// detections and follow it to the same poses as a new tracker, bit for bit
// (full: appearance models, adaptive weights, the prior's frame seeds;
// bt_det: the SoG colours it learns from its first frame).
TEST_CASE("a warmed-up or reset tracker tracks exactly as a new one") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  std::vector<TrackerInput> frames;
  for (int f = 0; f < 3; ++f) {
    Eigen::VectorXd q = TestPose(sk);
    q(sk.joint(sk.JointIndex("l_elbow")).dofs[0]) += 0.05 * f;
    for (int d = 0; d < sk.num_dofs(); ++d) {
      if (sk.dofs()[d].type == DofType::kTx) q(d) += 0.02 * f;
    }
    TrackerInput in;
    in.images = RenderViews(actor, cams, &q, nullptr);
    in.detections = ExactDetections(sk, cams, q);
    frames.push_back(in);
  }
  for (const TrackingMethod method : {TrackingMethod::kFull, TrackingMethod::kBtDet}) {
    INFO("method " << static_cast<int>(method));
    TrackerOptions o;
    o.method = method;
    auto run = [&](PoseTracker& t) {
      std::vector<Eigen::VectorXd> poses;
      for (const TrackerInput& in : frames) poses.push_back(t.Track(in).dofs);
      return poses;
    };
    PoseTracker fresh(actor, cams, o);
    const std::vector<Eigen::VectorXd> want = run(fresh);
    PoseTracker warmed(actor, cams, o);
    CHECK(warmed.WarmUp() > 0);
    CHECK_FALSE(warmed.initialised());
    PoseTracker reset(actor, cams, o);
    run(reset);
    reset.Reset();
    CHECK_FALSE(reset.initialised());
    const std::vector<Eigen::VectorXd> got_warmed = run(warmed), got_reset = run(reset);
    for (size_t f = 0; f < frames.size(); ++f) {
      INFO("frame " << f);
      CHECK(MeanJointError(sk, want[f], TestPose(sk)) < 0.1);  // tracked at all
      CHECK((got_warmed[f] - want[f]).cwiseAbs().maxCoeff() == 0.0);
      CHECK((got_reset[f] - want[f]).cwiseAbs().maxCoeff() == 0.0);
    }
  }
}

// The tracker's segmentation asked from elsewhere (a fusion node's capture
// nodes): two "nodes" of two views each, each with its own ViewSegmenters
// and its own copy of the images, rebuilding the prior's samples from their
// DOFs and sending the labels of their ROI as PNG. The track is the same as
// the tracker's own segmentation's, bit for bit, through a reset (the
// epoch resets the nodes' segmenters); a node that does not answer leaves
// its views without an image.
class TwoNodes : public ViewSegmentation {
 public:
  TwoNodes(const Actor& actor, const std::vector<Camera>& cams, const SegmenterOptions& o)
      : actor_(actor), a_(actor, cams, {0, 1}, o), b_(actor, cams, {2, 3}, o) {}
  std::vector<cv::Mat> images;
  bool b_answers = true;
  int requests = 0;
  void Segment(const SegmentationRequest& req, std::vector<ViewSegment>* out) override {
    ++requests;
    out->assign(4, ViewSegment{});
    const PriorSamples samples = PriorSamplesFromPoses(actor_, req.sample_dofs, req.prior);
    for (ViewSegmenters* node : {&a_, &b_}) {
      if (node == &b_ && !b_answers) continue;
      std::vector<ViewSegment> got;
      node->Segment(req, samples, images, &got);
      for (int v : node->views()) {
        ViewSegment s = got[v];
        if (!s.has_image) continue;
        const std::vector<unsigned char> png = EncodeRoiLabels(s.labels, s.roi);
        cv::Mat labels;
        REQUIRE(DecodeRoiLabels(png, s.labels.size(), s.roi, &labels));
        s.labels = labels;
        (*out)[v] = s;
      }
    }
  }

 private:
  const Actor& actor_;
  ViewSegmenters a_, b_;
};

TEST_CASE("segmentation asked from two nodes tracks bit for bit as the tracker's own") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const auto cams = Ring();
  std::vector<TrackerInput> frames;
  for (int f = 0; f < 4; ++f) {
    Eigen::VectorXd q = TestPose(sk);
    q(sk.joint(sk.JointIndex("r_elbow")).dofs[0]) += 0.06 * f;
    for (int d = 0; d < sk.num_dofs(); ++d) {
      if (sk.dofs()[d].type == DofType::kTy) q(d) += 0.03 * f;
    }
    TrackerInput in;
    in.images = RenderViews(actor, cams, &q, nullptr);
    in.detections = ExactDetections(sk, cams, q);
    frames.push_back(in);
  }
  TrackerOptions o;
  o.method = TrackingMethod::kFull;
  PoseTracker local(actor, cams, o), remote(actor, cams, o);
  TwoNodes nodes(actor, cams, o.segmenter);
  for (size_t f = 0; f < frames.size(); ++f) {
    INFO("frame " << f);
    if (f == 2) {  // a reset: both forget what they learned
      local.Reset();
      remote.Reset();
    }
    const TrackerResult want = local.Track(frames[f]);
    TrackerInput in;
    in.detections = frames[f].detections;  // no images here: they are at the nodes
    nodes.images = frames[f].images;
    in.segmentation = &nodes;
    const TrackerResult got = remote.Track(in);
    CHECK((got.dofs - want.dofs).cwiseAbs().maxCoeff() == 0.0);
    CHECK(got.rounds == want.rounds);
    for (int v = 0; v < 4; ++v) {
      CHECK(got.visibility[v] == want.visibility[v]);
      CHECK(cv::countNonZero(got.labels[v] != want.labels[v]) == 0);
    }
  }
  CHECK(nodes.requests >= static_cast<int>(frames.size()));
  // Node b silent: its views have no image; the track goes on from a's.
  nodes.b_answers = false;
  TrackerInput in;
  in.detections = frames.back().detections;
  nodes.images = frames.back().images;
  in.segmentation = &nodes;
  const TrackerResult r = remote.Track(in);
  CHECK(r.visibility[2] == ActorVisibility::kNoImage);
  CHECK(r.visibility[3] == ActorVisibility::kNoImage);
  CHECK(r.visibility[0] != ActorVisibility::kNoImage);
  CHECK(AllFinite(r.dofs));
}

}  // namespace
}  // namespace stagecap
