#include "tracking/sog_refine.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include <ceres/ceres.h>
#include <tbb/parallel_for.h>

#include "body/render.h"
#include "core/camera_ring.h"
#include "core/logging.h"
#include "core/options.h"
#include "tracking/image_sog.h"
#include "tracking/lbfgs.h"

namespace stagecap {

bool SogRefineOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(poses, 1);
  STAGECAP_CHECK_OPTION_GE(pose_spread, 0.0);
  STAGECAP_CHECK_OPTION_GE(cameras, 1);
  STAGECAP_CHECK_OPTION_GT(width, 0);
  STAGECAP_CHECK_OPTION_GT(height, 0);
  STAGECAP_CHECK_OPTION_GE(iterations, 1);
  STAGECAP_CHECK_OPTION_GE(prior_weight, 0.0);
  STAGECAP_CHECK_OPTION_GT(offset_scale_m, 0.0);
  STAGECAP_CHECK_OPTION_GT(min_sigma_m, 0.0);
  STAGECAP_CHECK_OPTION(energy.Check());
  return true;
}

namespace {

struct TrainingView {
  int pose = 0;
  Camera camera;
  std::vector<ImageGaussian> image;
};

// Parameters per Gaussian: offset (3), log sigma.
constexpr int kParams = 4;

SogBody Apply(const SogBody& base, const double* x, double min_sigma_m) {
  SogBody b = base;
  for (int i = 0; i < b.size(); ++i) {
    b.gaussians[i].offset_m = Eigen::Map<const Eigen::Vector3d>(x + kParams * i);
    b.gaussians[i].sigma_m = std::max(min_sigma_m, std::exp(x[kParams * i + 3]));
  }
  return b;
}

class RefineObjective : public ceres::FirstOrderFunction {
 public:
  RefineObjective(const Actor& actor, const std::vector<SkeletonState>& states,
                  const std::vector<TrainingView>& views, const SogRefineOptions& o)
      : actor_(actor), states_(states), views_(views), o_(o), x0_(kParams * actor.sog.size()) {
    for (int i = 0; i < actor.sog.size(); ++i) {
      x0_.segment<3>(kParams * i) = actor.sog.gaussians[i].offset_m;
      x0_(kParams * i + 3) = std::log(actor.sog.gaussians[i].sigma_m);
    }
  }
  const Eigen::VectorXd& x0() const { return x0_; }
  int NumParameters() const override { return static_cast<int>(x0_.size()); }

  // Mean energy over the views (and its gradient w.r.t. x when asked).
  double MeanEnergy(const double* x, Eigen::VectorXd* gradient) const {
    const SogBody body = Apply(actor_.sog, x, o_.min_sigma_m);
    const int n = static_cast<int>(views_.size());
    std::vector<double> e(n, 0.0);
    std::vector<std::vector<Eigen::Vector4d>> g(n);
    tbb::parallel_for(0, n, [&](int v) {
      const TrainingView& tv = views_[v];
      e[v] =
          SogOverlapEnergy(body, actor_.skeleton, states_[tv.pose], tv.camera, tv.image,
                           SogSimilarity::kLabel, o_.energy, nullptr, gradient ? &g[v] : nullptr);
    });
    double sum = 0;
    for (double ev : e) sum += ev;
    if (gradient) {
      gradient->setZero(x0_.size());
      for (int v = 0; v < n; ++v) {
        for (int i = 0; i < body.size(); ++i) {
          gradient->segment<3>(kParams * i) += g[v][i].head<3>();
          // sigma = exp(x): d/dx = sigma d/dsigma (0 where min_sigma binds).
          const double sigma = std::exp(x[kParams * i + 3]);
          if (sigma > o_.min_sigma_m) (*gradient)(kParams * i + 3) += g[v][i](3) * sigma;
        }
      }
      *gradient /= n;
    }
    return sum / n;
  }

  bool Evaluate(const double* x, double* cost, double* gradient) const override {
    Eigen::VectorXd g;
    const double mean_e = MeanEnergy(x, gradient ? &g : nullptr);
    const int m = actor_.sog.size();
    double prior = 0;
    const double s2 = o_.offset_scale_m * o_.offset_scale_m;
    const double w = o_.prior_weight / m;
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d d =
          Eigen::Map<const Eigen::Vector3d>(x + kParams * i) - x0_.segment<3>(kParams * i);
      const double ds = x[kParams * i + 3] - x0_(kParams * i + 3);
      prior += d.squaredNorm() / s2 + ds * ds;
      if (gradient) {
        g.segment<3>(kParams * i) -= 2 * w / s2 * d;
        g(kParams * i + 3) -= 2 * w * ds;
      }
    }
    *cost = -(mean_e - w * prior);
    if (gradient) Eigen::Map<Eigen::VectorXd>(gradient, g.size()) = -g;
    return true;
  }

 private:
  const Actor& actor_;
  const std::vector<SkeletonState>& states_;
  const std::vector<TrainingView>& views_;
  const SogRefineOptions& o_;
  Eigen::VectorXd x0_;
};

}  // namespace

SogBody RefineSogToMesh(const Actor& actor, const SogRefineOptions& o, SogRefineSummary* summary) {
  ThrowIfInvalid(o, "SogRefineOptions");
  if (actor.mesh.num_faces() == 0)
    throw std::invalid_argument("RefineSogToMesh: actor has no mesh");
  if (actor.sog.size() == 0) throw std::invalid_argument("RefineSogToMesh: actor has no SoG");
  const Skeleton& sk = actor.skeleton;
  // Training poses: the rest pose with the arms lowered, then random poses
  // around it (every rotation DOF Gaussian, clamped to the limits), standing
  // at the origin.
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  std::vector<SkeletonState> states;
  const int l_shoulder = sk.JointIndex("l_shoulder"), r_shoulder = sk.JointIndex("r_shoulder");
  for (int p = 0; p < o.poses; ++p) {
    Eigen::VectorXd q = sk.RestPose();
    for (int d = 0; d < sk.num_dofs(); ++d) {
      if (p > 0 && sk.dofs()[d].type == DofType::kRotation) q(d) += o.pose_spread * n01(rng);
    }
    // Arms from T towards the sides (the default skeleton's first shoulder DOF).
    if (l_shoulder >= 0 && !sk.joint(l_shoulder).dofs.empty())
      q(sk.joint(l_shoulder).dofs[0]) -= 1.0;
    if (r_shoulder >= 0 && !sk.joint(r_shoulder).dofs.empty())
      q(sk.joint(r_shoulder).dofs[0]) += 1.0;
    states.push_back(sk.ForwardKinematics(sk.ClampToLimits(q)));
  }
  // Cameras: a ring around the actor's rest pelvis, framing the body.
  const Eigen::Vector3d centre = states[0].world_p[0];
  CameraRingOptions ring;
  ring.num_cameras = o.cameras;
  ring.look_at_world = centre;
  ring.radius_m = 3.5;
  ring.height_m = centre.z() + 0.6;
  ring.width = o.width;
  ring.height = o.height;
  ring.horizontal_fov_deg = 60;
  ring.start_angle_deg = 15;
  const std::vector<Camera> cameras = MakeCameraRing(ring);
  std::vector<TrainingView> views;
  for (int p = 0; p < o.poses; ++p) {
    for (const Camera& c : cameras) views.push_back({p, c, {}});
  }
  std::vector<PosedMesh> posed(o.poses);
  for (int p = 0; p < o.poses; ++p) actor.PoseMesh(states[p], &posed[p]);
  tbb::parallel_for(0, static_cast<int>(views.size()), [&](int v) {
    TrainingView& tv = views[v];
    RenderTarget t;
    t.Reset(tv.camera.width, tv.camera.height, false, true);
    RenderMesh(tv.camera, actor.View(posed[tv.pose]), Lighting{}, &t);
    tv.image = BuildLabelSog(t.labels, cv::Rect(0, 0, tv.camera.width, tv.camera.height));
  });
  auto* objective = new RefineObjective(actor, states, views, o);
  Eigen::VectorXd x = objective->x0();
  const double before = objective->MeanEnergy(x.data(), nullptr);
  ceres::GradientProblem problem(objective);  // owns objective
  const auto so = LbfgsSolverOptions(o.iterations);
  ceres::GradientProblemSolver::Summary solver_summary;
  ceres::Solve(so, problem, x.data(), &solver_summary);
  SogBody refined = Apply(actor.sog, x.data(), o.min_sigma_m);
  if (summary) {
    summary->energy_before = before;
    summary->energy_after = objective->MeanEnergy(x.data(), nullptr);  // owned by problem
    summary->iterations = static_cast<int>(solver_summary.iterations.size());
    double moved = 0, ratio = 0;
    for (int i = 0; i < refined.size(); ++i) {
      moved += (refined.gaussians[i].offset_m - actor.sog.gaussians[i].offset_m).norm();
      ratio += refined.gaussians[i].sigma_m / actor.sog.gaussians[i].sigma_m;
    }
    summary->mean_offset_change_m = moved / refined.size();
    summary->mean_sigma_ratio = ratio / refined.size();
  }
  return refined;
}

bool EnsureSogRefined(Actor* actor, const SogRefineOptions& options) {
  if (actor->sog_refined || actor->mesh.num_faces() == 0 || actor->sog.size() == 0) return false;
  SogRefineSummary s;
  actor->sog = RefineSogToMesh(*actor, options, &s);
  actor->sog_refined = true;
  GetLogger("tracking")
      ->info(
          "SoG body refined against the mesh: mean overlap {:.4f} -> {:.4f} ({} views, {} "
          "iterations), Gaussians moved {:.1f} mm on average, sigma x{:.3f}",
          s.energy_before, s.energy_after, options.poses * options.cameras, s.iterations,
          1000 * s.mean_offset_change_m, s.mean_sigma_ratio);
  return true;
}

}  // namespace stagecap
