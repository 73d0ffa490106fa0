#include "tracking/energy.h"

#include <cmath>

#include "core/options.h"

namespace stagecap {

bool SogEnergyOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(cutoff, 0.0);
  STAGECAP_CHECK_OPTION_GT(color_radius, 0.0);
  STAGECAP_CHECK_OPTION_GE(silhouette_weight, 0.0);
  STAGECAP_CHECK_OPTION_LE(silhouette_weight, 1.0);
  STAGECAP_CHECK_OPTION_GE(color_silhouette_weight, 0.0);
  STAGECAP_CHECK_OPTION_LE(color_silhouette_weight, 1.0);
  STAGECAP_CHECK_OPTION_GE(clamp_softness, 0.0);
  STAGECAP_CHECK_OPTION_GE(color_clamp_softness, 0.0);
  return true;
}

bool ViewDetections::empty() const {
  for (double c : confidence) {
    if (c > 0) return false;
  }
  return true;
}

namespace {

double Wendland(double r) {
  if (r >= 1) return 0;
  const double a = 1 - r;
  return a * a * a * a * (4 * r + 1);
}

// A visible model Gaussian in one view.
struct ProjectedBlob {
  int index = 0;
  Eigen::Vector3d c_world, p_cam;
  Eigen::Vector2d m;
  double s = 0;
  Eigen::Matrix<double, 2, 3> J_uv_cam;
};

// The clamp min(x, c) of a coverage x at the self-overlap c, or with
// softness k > 0 its smooth version, the soft minimum
//   f(x, c) = -t log(exp(-x / t) + exp(-c / t)),  t = k c,
// which is below min(x, c) by at most t log 2 and keeps rising past x = c
// (the hard clamp's plateau becomes a maximum). Returns f; df/dx and df/dc.
double Clamp(double x, double c, double k, double* df_dx, double* df_dc) {
  if (k <= 0 || c <= 0) {
    *df_dx = x < c ? 1.0 : 0.0;
    *df_dc = x < c ? 0.0 : 1.0;
    return std::min(x, c);
  }
  const double t = k * c;
  const double lo = std::min(x, c);
  const double soft = std::log1p(std::exp(-std::abs(x - c) / t));
  *df_dx = 1.0 / (1.0 + std::exp((x - c) / t));
  // log Z = -lo / t + soft; df/dc = -k log Z - (df/dx) x / c.
  *df_dc = -k * (-lo / t + soft) - *df_dx * x / c;
  return lo - t * soft;
}

}  // namespace

double SogOverlapEnergy(const SogBody& sog, const Skeleton& sk, const SkeletonState& state,
                        const Camera& camera, const std::vector<ImageGaussian>& image,
                        SogSimilarity similarity, const SogEnergyOptions& o,
                        Eigen::VectorXd* gradient, std::vector<Eigen::Vector4d>* model_gradient) {
  if (gradient) gradient->setZero(sk.num_dofs());
  if (model_gradient) model_gradient->assign(sog.size(), Eigen::Vector4d::Zero());
  if (image.empty()) return 0;
  const bool any_gradient = gradient || model_gradient;
  const double softness =
      similarity == SogSimilarity::kLabel ? o.clamp_softness : o.color_clamp_softness;
  const double f = 0.5 * (camera.fx + camera.fy);
  std::vector<ProjectedBlob> blobs;
  blobs.reserve(sog.size());
  for (int i = 0; i < sog.size(); ++i) {
    const SogGaussian& g = sog.gaussians[i];
    ProjectedBlob b;
    b.index = i;
    b.c_world = state.world_p[g.joint] + state.world_R[g.joint] * g.offset_m;
    b.p_cam = camera.cam_from_world * b.c_world;
    if (b.p_cam.z() <= Camera::kMinDepthM) continue;
    b.m = camera.ImageFromCam(b.p_cam, any_gradient ? &b.J_uv_cam : nullptr);
    b.s = g.sigma_m * f / b.p_cam.z();
    blobs.push_back(b);
  }
  double total_self = 0, energy = 0;
  // Per blob: dE/dm (2) and dE/ds, before normalisation.
  std::vector<Eigen::Vector2d> g_m(blobs.size(), Eigen::Vector2d::Zero());
  std::vector<double> g_s(blobs.size(), 0.0);
  struct Term {
    int blob;
    double w;  // sim x D_ij
    double a, b, d2;
    Eigen::Vector2d diff;
  };
  std::vector<Term> terms;
  const double cutoff2 = o.cutoff * o.cutoff;
  // Model side: each model Gaussian's overlap with the silhouette (label
  // images: any image Gaussian) or with the image Gaussians of a similar
  // colour (colour images, sim-weighted), clamped at its self-overlap.
  const bool label = similarity == SogSimilarity::kLabel;
  const double w = label ? o.silhouette_weight : o.color_silhouette_weight;
  const bool model_side = w > 0;
  std::vector<double> S_m(blobs.size(), 0.0), gs_m(blobs.size(), 0.0);
  std::vector<Eigen::Vector2d> gm_m(blobs.size(), Eigen::Vector2d::Zero());
  for (const ImageGaussian& img : image) {
    const double b = img.sigma_px * img.sigma_px;
    const double self = M_PI * b;  // D_jj = 2 pi b^2 / (2 b)
    total_self += self;
    double sum = 0;
    terms.clear();
    for (size_t k = 0; k < blobs.size(); ++k) {
      const ProjectedBlob& mb = blobs[k];
      const SogGaussian& g = sog.gaussians[mb.index];
      double sim = 0;
      if (label) {
        sim = g.label == img.label ? 1.0 : 0.0;
      } else {
        sim = Wendland((g.color_rgb - img.color).norm() / o.color_radius);
      }
      const double model_sim = label ? 1.0 : sim;
      if (sim <= 0 && (!model_side || model_sim <= 0)) continue;
      const double a = mb.s * mb.s;
      const Eigen::Vector2d diff = mb.m - img.mean_px;
      const double d2 = diff.squaredNorm();
      if (d2 > cutoff2 * (a + b)) continue;
      const double D = 2 * M_PI * a * b / (a + b) * std::exp(-d2 / (2 * (a + b)));
      if (model_side && model_sim > 0) {
        const double Dm = model_sim * D;
        S_m[k] += Dm;
        if (any_gradient) {
          const double ab = a + b;
          gm_m[k] += -Dm * diff / ab;
          gs_m[k] += Dm * (b / (a * ab) + d2 / (2 * ab * ab)) * 2 * mb.s;
        }
      }
      if (sim <= 0) continue;
      sum += sim * D;
      if (any_gradient) terms.push_back({static_cast<int>(k), sim * D, a, b, d2, diff});
    }
    double df_dsum, df_dself;
    energy += Clamp(sum, self, softness, &df_dsum, &df_dself);
    if (df_dsum > 0) {
      for (const Term& t : terms) {
        // dD/dm_i = -D (m_i - m_j) / (a + b); dD/da = D (b / (a (a + b)) + d2 / (2 (a + b)^2)).
        const double ab = t.a + t.b;
        g_m[t.blob] += -df_dsum * t.w * t.diff / ab;
        const double dDda = t.w * (t.b / (t.a * ab) + t.d2 / (2 * ab * ab));
        g_s[t.blob] += df_dsum * dDda * 2 * std::sqrt(t.a);
      }
    }
  }
  if (total_self <= 0) return 0;
  double e_model = 0, z_model = 0;
  // Per model Gaussian: d clamp / d coverage and d clamp / d self-overlap.
  std::vector<double> df_dx_m(blobs.size(), 0.0), df_dc_m(blobs.size(), 0.0);
  if (model_side) {
    for (size_t k = 0; k < blobs.size(); ++k) {
      const double self = M_PI * blobs[k].s * blobs[k].s;
      e_model += Clamp(S_m[k], self, softness, &df_dx_m[k], &df_dc_m[k]);
      z_model += self;
    }
    e_model = z_model > 0 ? e_model / z_model : 0;
  }
  if (any_gradient) {
    // Combine per blob: (1 - w) dE_img + w dE_model (quotient rule for the
    // model side: its normaliser sum_i pi s_i^2 moves with the pose).
    for (size_t k = 0; k < blobs.size(); ++k) {
      g_m[k] *= (1 - w) / total_self;
      g_s[k] *= (1 - w) / total_self;
      if (!model_side || z_model <= 0) continue;
      const double s = blobs[k].s;
      const Eigen::Vector2d dN_dm = df_dx_m[k] * gm_m[k];
      const double dN_ds = df_dx_m[k] * gs_m[k] + df_dc_m[k] * 2 * M_PI * s;
      g_m[k] += w * dN_dm / z_model;
      g_s[k] += w * (dN_ds - e_model * 2 * M_PI * s) / z_model;
    }
    const Eigen::Matrix3d R_cw = camera.cam_from_world.rotation.toRotationMatrix();
    Eigen::Matrix<double, 3, Eigen::Dynamic> J;
    for (size_t k = 0; k < blobs.size(); ++k) {
      if (g_m[k].isZero() && g_s[k] == 0) continue;
      const ProjectedBlob& mb = blobs[k];
      const SogGaussian& g = sog.gaussians[mb.index];
      // s = sigma f / z: ds/dp_cam = (0, 0, -sigma f / z^2).
      Eigen::Vector3d g_cam = mb.J_uv_cam.transpose() * g_m[k];
      g_cam.z() += g_s[k] * (-g.sigma_m * f / (mb.p_cam.z() * mb.p_cam.z()));
      const Eigen::Vector3d g_world = R_cw.transpose() * g_cam;
      if (gradient) {
        sk.PointJacobian(state, g.joint, mb.c_world, &J);
        gradient->noalias() += J.transpose() * g_world;
      }
      if (model_gradient) {
        // c = p_joint + R_joint offset; s = sigma f / z.
        (*model_gradient)[mb.index].head<3>() = state.world_R[g.joint].transpose() * g_world;
        (*model_gradient)[mb.index](3) = g_s[k] * f / mb.p_cam.z();
      }
    }
  }
  return (1 - w) * energy / total_self + w * e_model;
}

ViewDetections ToViewDetections(const JointDetection& d) {
  ViewDetections v;
  if (!d.person_found) return v;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    v.uv[k] = d.joints[k].uv_px;
    v.confidence[k] = d.joints[k].confidence;
  }
  return v;
}

DetectorJointOffsets ZeroDetectorOffsets() {
  DetectorJointOffsets o;
  for (auto& v : o) v.setZero();
  return o;
}

Eigen::Vector3d DetectedPoint(const Skeleton& sk, const SkeletonState& state, int k,
                              const DetectorJointOffsets* offsets) {
  const int joint = sk.CanonicalIndex(static_cast<CanonicalJoint>(k));
  if (!offsets) return state.world_p[joint];
  return state.world_p[joint] + state.world_R[joint] * (*offsets)[k];
}

double DetectionEnergy(const Skeleton& sk, const SkeletonState& state, const Camera& camera,
                       const ViewDetections& det, double tau_px, Eigen::VectorXd* gradient,
                       const DetectorJointOffsets* offsets) {
  if (gradient) gradient->setZero(sk.num_dofs());
  double total_c = 0, energy = 0;
  const double tau2 = tau_px * tau_px;
  Eigen::Matrix<double, 3, Eigen::Dynamic> J;
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    const double c = det.confidence[k];
    if (c <= 0) continue;
    const int joint = sk.CanonicalIndex(static_cast<CanonicalJoint>(k));
    const Eigen::Vector3d p = DetectedPoint(sk, state, k, offsets);  // rigid with `joint`
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> J_uv;
    total_c += c;
    if (!camera.ProjectWithJacobian(p, &uv, gradient ? &J_uv : nullptr)) {
      energy += c;  // behind the camera: the worst a detection can cost
      continue;
    }
    const Eigen::Vector2d r = uv - det.uv[k];
    const double e2 = r.squaredNorm();
    energy += c * e2 / (e2 + tau2);
    if (gradient) {
      const double drho = tau2 / ((e2 + tau2) * (e2 + tau2));  // d rho / d e2
      const Eigen::Vector3d g_world = J_uv.transpose() * (c * drho * 2 * r);
      sk.PointJacobian(state, joint, p, &J);
      gradient->noalias() += J.transpose() * g_world;
    }
  }
  if (total_c <= 0) return 0;
  if (gradient) *gradient /= total_c;
  return energy / total_c;
}

}  // namespace stagecap
