#include "tracking/energy.h"

#include <random>

#include <catch2/catch.hpp>

#include "body/actor.h"
#include "body/render.h"
#include "core/camera_ring.h"
#include "core/random.h"

namespace stagecap {
namespace {

const Actor& TestActor() {
  static const Actor actor = BuildDefaultActor();
  return actor;
}

Camera TestCamera(double distortion = -0.08) {
  CameraRingOptions o;
  o.num_cameras = 3;
  o.look_at_world = {0, 0, 0.95};
  o.distortion = {distortion, 0.01, 0, 0, 0};
  return MakeCameraRing(o)[1];
}

Eigen::VectorXd RandomPose(const Skeleton& sk, std::mt19937_64& rng, double spread) {
  std::normal_distribution<double> n01(0, 1);
  Eigen::VectorXd q = sk.RestPose();
  for (int d = 0; d < sk.num_dofs(); ++d) {
    q(d) = sk.dofs()[d].type == DofType::kRotation ? spread * n01(rng) : 0.05 * n01(rng);
  }
  // Arms down-ish so the body is not a T.
  q(sk.joint(sk.JointIndex("l_shoulder")).dofs[0]) -= 1.0;
  q(sk.joint(sk.JointIndex("r_shoulder")).dofs[0]) += 1.0;
  return sk.ClampToLimits(q);
}

cv::Mat RenderLabels(const Actor& actor, const Eigen::VectorXd& q, const Camera& cam) {
  PosedMesh posed;
  actor.PoseMesh(actor.skeleton.ForwardKinematics(q), &posed);
  RenderTarget t;
  t.Reset(cam.width, cam.height, false, true);
  RenderMesh(cam, actor.View(posed), Lighting{}, &t);
  return t.labels;
}

// Central differences of f over every DOF.
template <typename F>
Eigen::VectorXd NumericGradient(const Eigen::VectorXd& q, F&& f, double h) {
  Eigen::VectorXd g(q.size());
  for (int d = 0; d < q.size(); ++d) {
    Eigen::VectorXd a = q, b = q;
    a(d) += h;
    b(d) -= h;
    g(d) = (f(a) - f(b)) / (2 * h);
  }
  return g;
}

// The view energy of energy.h term by term over every (model, image) pair,
// without the pair search: the reference the fast evaluation must equal.
double ReferenceOverlapEnergy(const SogBody& sog, const SkeletonState& state, const Camera& cam,
                              const std::vector<ImageGaussian>& image, SogSimilarity similarity,
                              const SogEnergyOptions& o) {
  const bool label = similarity == SogSimilarity::kLabel;
  const double k = label ? o.clamp_softness : o.color_clamp_softness;
  const double w = label ? o.silhouette_weight : o.color_silhouette_weight;
  auto clamp = [&](double x, double c) {
    if (k <= 0 || c <= 0) return std::min(x, c);
    const double t = k * c;
    return -t * std::log(std::exp(-x / t) + std::exp(-c / t));
  };
  const double f = 0.5 * (cam.fx + cam.fy);
  std::vector<Eigen::Vector2d> m;
  std::vector<double> a;
  std::vector<int> index;
  for (int i = 0; i < sog.size(); ++i) {
    const SogGaussian& g = sog.gaussians[i];
    const Eigen::Vector3d p_cam =
        cam.cam_from_world * (state.world_p[g.joint] + state.world_R[g.joint] * g.offset_m);
    if (p_cam.z() <= Camera::kMinDepthM) continue;
    m.push_back(cam.ImageFromCam(p_cam));
    a.push_back(std::pow(g.sigma_m * f / p_cam.z(), 2));
    index.push_back(i);
  }
  auto sim_of = [&](int i, const ImageGaussian& img) {
    const SogGaussian& g = sog.gaussians[index[i]];
    if (label) return g.label == img.label ? 1.0 : 0.0;
    const double r = (g.color_rgb - img.color).norm() / o.color_radius;
    return r >= 1 ? 0.0 : std::pow(1 - r, 4) * (4 * r + 1);
  };
  auto overlap = [&](int i, const ImageGaussian& img) {
    const double b = img.sigma_px * img.sigma_px, d2 = (m[i] - img.mean_px).squaredNorm();
    if (d2 > o.cutoff * o.cutoff * (a[i] + b)) return 0.0;
    return 2 * M_PI * a[i] * b / (a[i] + b) * std::exp(-d2 / (2 * (a[i] + b)));
  };
  double e_image = 0, z_image = 0;
  for (const ImageGaussian& img : image) {
    double sum = 0;
    for (size_t i = 0; i < m.size(); ++i) sum += sim_of(i, img) * overlap(i, img);
    const double self = M_PI * img.sigma_px * img.sigma_px;
    e_image += clamp(sum, self);
    z_image += self;
  }
  double e_model = 0, z_model = 0;
  for (size_t i = 0; i < m.size(); ++i) {
    double sum = 0;
    for (const ImageGaussian& img : image) sum += (label ? 1.0 : sim_of(i, img)) * overlap(i, img);
    e_model += clamp(sum, M_PI * a[i]);
    z_model += M_PI * a[i];
  }
  return (1 - w) * e_image / z_image + w * (z_model > 0 ? e_model / z_model : 0);
}

TEST_CASE("SoG overlap energy: the pair search finds every pair (equals the all-pairs sum)") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const Camera cam = TestCamera();
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::VectorXd truth = RandomPose(sk, rng, 0.15);
    std::vector<ImageGaussian> image =
        BuildLabelSog(RenderLabels(actor, truth, cam), cv::Rect(0, 0, cam.width, cam.height));
    // Leaves of every size class, from 1 px to well beyond the quad-tree's.
    for (int extra = 0; extra < 40; ++extra) {
      ImageGaussian g = image[extra * 7 % image.size()];
      g.sigma_px = std::pow(2.0, extra % 7 - 1);
      g.mean_px += Eigen::Vector2d(extra - 20.0, 3.0 * (extra % 5));
      image.push_back(g);
    }
    for (auto& g : image) g.color = actor.sog.gaussians[g.label].color_rgb;
    Eigen::VectorXd q = truth;
    for (int d = 0; d < q.size(); ++d) q(d) += 0.05 * std::normal_distribution<double>(0, 1)(rng);
    const SkeletonState st = sk.ForwardKinematics(q);
    for (SogSimilarity sim : {SogSimilarity::kLabel, SogSimilarity::kColor}) {
      for (double cutoff : {2.0, 3.5, 6.0}) {
        SogEnergyOptions eo;
        eo.cutoff = cutoff;
        const double fast = SogOverlapEnergy(actor.sog, sk, st, cam, image, sim, eo, nullptr);
        const double reference = ReferenceOverlapEnergy(actor.sog, st, cam, image, sim, eo);
        INFO("trial " << trial << " cutoff " << cutoff);
        CHECK(fast > 0.01);
        CHECK(fast == Approx(reference).epsilon(1e-12));
      }
    }
  }
}

TEST_CASE("SoG overlap energy: analytic gradient equals finite differences") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const Camera cam = TestCamera();
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::VectorXd truth = RandomPose(sk, rng, 0.15);
    const cv::Mat labels = RenderLabels(actor, truth, cam);
    const auto image = BuildLabelSog(labels, cv::Rect(0, 0, cam.width, cam.height));
    REQUIRE(image.size() > 50);
    // Evaluate away from the truth so many pairs are partial overlaps.
    Eigen::VectorXd q = truth;
    for (int d = 0; d < q.size(); ++d) q(d) += 0.05 * std::normal_distribution<double>(0, 1)(rng);
    for (SogSimilarity sim : {SogSimilarity::kLabel, SogSimilarity::kColor}) {
      // The hard clamp (softness 0) and a soft one.
      for (double softness : {0.0, 0.3}) {
        std::vector<ImageGaussian> img = image;
        if (sim == SogSimilarity::kColor) {
          for (auto& g : img)
            g.color = actor.sog.gaussians[0].color_rgb * (g.label == 3 ? 1.0 : 0.9);
        }
        SogEnergyOptions eo;
        eo.clamp_softness = softness;
        eo.color_clamp_softness = softness;
        auto energy = [&](const Eigen::VectorXd& x) {
          return SogOverlapEnergy(actor.sog, sk, sk.ForwardKinematics(x), cam, img, sim, eo,
                                  nullptr);
        };
        Eigen::VectorXd analytic;
        const double e =
            SogOverlapEnergy(actor.sog, sk, sk.ForwardKinematics(q), cam, img, sim, eo, &analytic);
        CHECK(e > 0.05);
        CHECK(e < 1.0);
        const Eigen::VectorXd numeric = NumericGradient(q, energy, 1e-6);
        INFO("trial " << trial << " softness " << softness << " |numeric| " << numeric.norm()
                      << " |analytic| " << analytic.norm());
        CHECK((analytic - numeric).norm() <= 1e-5 * numeric.norm() + 1e-9);
      }
    }
  }
}

TEST_CASE("SoG overlap energy: gradient w.r.t. the body's Gaussians equals finite differences") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const Camera cam = TestCamera();
  std::mt19937_64 rng(11);
  const Eigen::VectorXd q = RandomPose(sk, rng, 0.15);
  const SkeletonState st = sk.ForwardKinematics(q);
  const auto image =
      BuildLabelSog(RenderLabels(actor, q, cam), cv::Rect(0, 0, cam.width, cam.height));
  // Parameters off the fitted values, so overlaps are partial.
  SogBody body = actor.sog;
  std::normal_distribution<double> n01(0, 1);
  for (auto& g : body.gaussians) {
    g.offset_m += 0.02 * DrawVector<3>(n01, rng);
    g.sigma_m *= 1 + 0.1 * n01(rng);
  }
  for (double softness : {0.0, 0.3}) {
    SogEnergyOptions eo;
    eo.clamp_softness = softness;
    std::vector<Eigen::Vector4d> analytic;
    SogOverlapEnergy(body, sk, st, cam, image, SogSimilarity::kLabel, eo, nullptr, &analytic);
    REQUIRE(analytic.size() == body.gaussians.size());
    double err2 = 0, norm2 = 0;
    for (int i = 0; i < body.size(); ++i) {
      for (int p = 0; p < 4; ++p) {
        const double h = 1e-7;
        SogBody a = body, b = body;
        if (p < 3) {
          a.gaussians[i].offset_m(p) += h;
          b.gaussians[i].offset_m(p) -= h;
        } else {
          a.gaussians[i].sigma_m += h;
          b.gaussians[i].sigma_m -= h;
        }
        const double numeric =
            (SogOverlapEnergy(a, sk, st, cam, image, SogSimilarity::kLabel, eo, nullptr) -
             SogOverlapEnergy(b, sk, st, cam, image, SogSimilarity::kLabel, eo, nullptr)) /
            (2 * h);
        err2 += (analytic[i](p) - numeric) * (analytic[i](p) - numeric);
        norm2 += numeric * numeric;
      }
    }
    INFO("softness " << softness << " |numeric| " << std::sqrt(norm2));
    CHECK(norm2 > 0);
    CHECK(std::sqrt(err2) <= 1e-5 * std::sqrt(norm2) + 1e-9);
  }
}

TEST_CASE("detection energy: gradient equals finite differences, outliers are bounded") {
  const Skeleton& sk = TestActor().skeleton;
  const Camera cam = TestCamera(-0.12);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0, 6.0);
  const Eigen::VectorXd truth = RandomPose(sk, rng, 0.2);
  const SkeletonState st = sk.ForwardKinematics(truth);
  ViewDetections det;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    det.uv[k] = *cam.Project(st.world_p[sk.CanonicalIndex(static_cast<CanonicalJoint>(k))]) +
                DrawVector<2>(noise, rng);
    det.confidence[k] = 0.3 + 0.7 * (k % 3) / 2.0;
  }
  det.uv[4] += Eigen::Vector2d(300, -200);  // an outlier
  Eigen::VectorXd q = truth;
  for (int d = 0; d < q.size(); ++d) q(d) += 0.03 * std::normal_distribution<double>(0, 1)(rng);
  auto energy = [&](const Eigen::VectorXd& x) {
    return DetectionEnergy(sk, sk.ForwardKinematics(x), cam, det, 8.0, nullptr);
  };
  Eigen::VectorXd analytic;
  const double e = DetectionEnergy(sk, sk.ForwardKinematics(q), cam, det, 8.0, &analytic);
  CHECK(e > 0);
  CHECK(e < 1);
  const Eigen::VectorXd numeric = NumericGradient(q, energy, 1e-6);
  CHECK((analytic - numeric).norm() <= 1e-5 * numeric.norm() + 1e-12);
  // With detector offsets (points rigidly attached to the joints' frames).
  DetectorJointOffsets offsets = ZeroDetectorOffsets();
  for (int k = 0; k < kNumCanonicalJoints; ++k)
    offsets[k] = Eigen::Vector3d(0.03, -0.02, 0.05 * (k % 2));
  auto energy_o = [&](const Eigen::VectorXd& x) {
    return DetectionEnergy(sk, sk.ForwardKinematics(x), cam, det, 8.0, nullptr, &offsets);
  };
  Eigen::VectorXd analytic_o;
  const double e_o =
      DetectionEnergy(sk, sk.ForwardKinematics(q), cam, det, 8.0, &analytic_o, &offsets);
  CHECK(e_o != Approx(e));
  const Eigen::VectorXd numeric_o = NumericGradient(q, energy_o, 1e-6);
  CHECK((analytic_o - numeric_o).norm() <= 1e-5 * numeric_o.norm() + 1e-12);
  // The outlier costs at most its confidence share, however far it is.
  ViewDetections far = det;
  far.uv[4] += Eigen::Vector2d(5000, 0);
  const double e_far = DetectionEnergy(sk, sk.ForwardKinematics(q), cam, far, 8.0, nullptr);
  double total_c = 0;
  for (double c : det.confidence) total_c += c;
  CHECK(e_far - e < det.confidence[4] / total_c);
}

TEST_CASE("SoG overlap is highest at the true pose (clean labels)") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const Camera cam = TestCamera();
  std::mt19937_64 rng(11);
  const Eigen::VectorXd truth = RandomPose(sk, rng, 0.1);
  const auto image =
      BuildLabelSog(RenderLabels(actor, truth, cam), cv::Rect(0, 0, cam.width, cam.height));
  const double at_truth = SogOverlapEnergy(actor.sog, sk, sk.ForwardKinematics(truth), cam, image,
                                           SogSimilarity::kLabel, {}, nullptr);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::VectorXd q = truth;
    for (int d = 0; d < q.size(); ++d) q(d) += 0.1 * std::normal_distribution<double>(0, 1)(rng);
    const double perturbed = SogOverlapEnergy(actor.sog, sk, sk.ForwardKinematics(q), cam, image,
                                              SogSimilarity::kLabel, {}, nullptr);
    CHECK(perturbed < at_truth);
  }
}

// Colour images (BT): the model side keeps a body that moves towards the
// camera from scoring higher (its projected Gaussians grow and cover more
// image Gaussians of a similar colour: the colour SoG tiles the background
// too).
TEST_CASE("colour SoG energy: the model side stops the body drifting towards the camera") {
  const Actor& actor = TestActor();
  const Skeleton& sk = actor.skeleton;
  const Camera cam = TestCamera();
  std::mt19937_64 rng(5);
  const Eigen::VectorXd truth = RandomPose(sk, rng, 0.1);
  // Flat ambient light: the rendered colour is the albedo. The background is
  // the mean body colour, so background leaves are partly similar.
  Eigen::Vector3d mean_rgb = Eigen::Vector3d::Zero();
  for (const SogGaussian& g : actor.sog.gaussians) mean_rgb += g.color_rgb;
  mean_rgb /= actor.sog.size();
  PosedMesh posed;
  actor.PoseMesh(sk.ForwardKinematics(truth), &posed);
  RenderTarget t;
  t.Reset(cam.width, cam.height, true, false, cv::Vec3f(mean_rgb.x(), mean_rgb.y(), mean_rgb.z()));
  Lighting light;
  light.ambient_rgb.setOnes();
  RenderMesh(cam, actor.View(posed), light, &t);
  const auto image = BuildColorSog(ToSrgb8(t.color), cv::Rect(0, 0, cam.width, cam.height));
  // The same pose moved 0.3 m / 0.6 m towards the camera.
  const Eigen::Vector3d toward =
      (cam.CenterWorld() - sk.ForwardKinematics(truth).world_p[0]).normalized();
  auto moved = [&](double d) {
    Eigen::VectorXd q = truth;
    for (int k = 0; k < sk.num_dofs(); ++k) {
      const DofType type = sk.dofs()[k].type;
      if (type != DofType::kRotation) q(k) += d * toward(static_cast<int>(type));
    }
    return q;
  };
  for (double w : {0.0, 0.5}) {
    SogEnergyOptions eo;
    eo.color_silhouette_weight = w;
    auto energy = [&](const Eigen::VectorXd& q) {
      return SogOverlapEnergy(actor.sog, sk, sk.ForwardKinematics(q), cam, image,
                              SogSimilarity::kColor, eo, nullptr);
    };
    const double e0 = energy(truth), e1 = energy(moved(0.3)), e2 = energy(moved(0.6));
    INFO("w " << w << ": E(truth) " << e0 << " E(0.3 m closer) " << e1 << " E(0.6 m closer) "
              << e2);
    if (w > 0) {
      CHECK(e0 > e1);
      CHECK(e0 > e2);
    } else {
      // Stoll's image side alone prefers the body nearer the camera.
      CHECK(e2 > e0);
    }
  }
}

}  // namespace
}  // namespace stagecap
