#include "tracking/energy.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/check.h"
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

// Image Gaussians bucketed for the pair search: class c holds sigma^2 in
// (4^(c-1), 4^c] (c = 0: <= 1), each class a uniform grid (CSR cell lists)
// over its bounding box, with cells about the reach of a typical model
// Gaussian, so a query visits a few cells. A model Gaussian of variance a
// meets the image Gaussians j with |m - m_j|^2 <= cutoff^2 (a + b_j).
class ImageSogGrid {
 public:
  void Build(const std::vector<ImageGaussian>& image, double cutoff) {
    cutoff_ = cutoff;
    for (Class& c : classes_) c.count = 0;
    class_of_.resize(image.size());
    for (size_t j = 0; j < image.size(); ++j) {
      const double b = image[j].sigma_px * image[j].sigma_px;
      int c = 0;
      for (double bound = 1; b > bound && c < kClasses - 1; bound *= 4) ++c;
      class_of_[j] = c;
      Class& k = classes_[c];
      if (k.count++ == 0) {
        k.b_max = b;
        k.lo = k.hi = image[j].mean_px;
      } else {
        k.b_max = std::max(k.b_max, b);
        k.lo = k.lo.cwiseMin(image[j].mean_px);
        k.hi = k.hi.cwiseMax(image[j].mean_px);
      }
    }
    for (Class& k : classes_) {
      if (k.count == 0) continue;
      // Cells about the reach of an 8 px model Gaussian.
      k.cell = std::max(4.0, cutoff * std::sqrt(k.b_max + 64.0));
      k.nx = static_cast<int>((k.hi.x() - k.lo.x()) / k.cell) + 1;
      k.ny = static_cast<int>((k.hi.y() - k.lo.y()) / k.cell) + 1;
      k.start.assign(static_cast<size_t>(k.nx) * k.ny + 1, 0);
    }
    cell_of_.resize(image.size());
    for (size_t j = 0; j < image.size(); ++j) {
      Class& k = classes_[class_of_[j]];
      const int cx = static_cast<int>((image[j].mean_px.x() - k.lo.x()) / k.cell);
      const int cy = static_cast<int>((image[j].mean_px.y() - k.lo.y()) / k.cell);
      cell_of_[j] = cy * k.nx + cx;
      ++k.start[cell_of_[j] + 1];
    }
    for (Class& k : classes_) {
      if (k.count == 0) continue;
      for (size_t i = 1; i < k.start.size(); ++i) k.start[i] += k.start[i - 1];
      k.items.resize(k.count);
      k.fill.assign(k.start.begin(), k.start.end() - 1);
    }
    for (size_t j = 0; j < image.size(); ++j) {
      Class& k = classes_[class_of_[j]];
      k.items[k.fill[cell_of_[j]]++] = static_cast<int>(j);
    }
    // The positions and variances in cell order, contiguous: a query reads
    // them in sequence and touches image[j] only for the pairs that pass.
    for (Class& k : classes_) {
      k.packed.resize(k.count);
      for (int i = 0; i < k.count; ++i) {
        const ImageGaussian& g = image[k.items[i]];
        k.packed[i] = {g.mean_px.x(), g.mean_px.y(), g.sigma_px * g.sigma_px, k.items[i]};
      }
    }
  }

  // One image Gaussian as the pair search reads it.
  struct Candidate {
    double x, y, b;  // mean (px), variance (px^2)
    int index;       // into the image SoG
  };

  // Calls f(candidate) for every image Gaussian that may lie within reach of
  // a model Gaussian at m with variance a (a superset; the caller tests exactly).
  template <typename F>
  void ForEachCandidate(const Eigen::Vector2d& m, double a, F&& f) const {
    for (const Class& k : classes_) {
      if (k.count == 0) continue;
      const double r = cutoff_ * std::sqrt(a + k.b_max);
      const int x0 = std::max(0, static_cast<int>(std::floor((m.x() - r - k.lo.x()) / k.cell)));
      const int x1 =
          std::min(k.nx - 1, static_cast<int>(std::floor((m.x() + r - k.lo.x()) / k.cell)));
      const int y0 = std::max(0, static_cast<int>(std::floor((m.y() - r - k.lo.y()) / k.cell)));
      const int y1 =
          std::min(k.ny - 1, static_cast<int>(std::floor((m.y() + r - k.lo.y()) / k.cell)));
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const int c = y * k.nx + x;
          for (int i = k.start[c]; i < k.start[c + 1]; ++i) f(k.packed[i]);
        }
      }
    }
  }

 private:
  static constexpr int kClasses = 6;  // sigma up to 1, 2, 4, 8, 16, more (px)
  struct Class {
    int count = 0;
    double b_max = 0, cell = 1;
    Eigen::Vector2d lo, hi;
    int nx = 0, ny = 0;
    std::vector<int> start, items, fill;
    std::vector<Candidate> packed;  // items' Gaussians, same order
  };
  double cutoff_ = 0;
  std::array<Class, kClasses> classes_;
  std::vector<int> class_of_, cell_of_;
};

}  // namespace

struct SogImageIndex::Impl {
  ImageSogGrid grid;
  double cutoff = 0;
  size_t size = 0;
};

SogImageIndex::SogImageIndex(const std::vector<ImageGaussian>& image, double cutoff)
    : impl_(std::make_unique<Impl>()) {
  impl_->grid.Build(image, cutoff);
  impl_->cutoff = cutoff;
  impl_->size = image.size();
}
SogImageIndex::~SogImageIndex() = default;
SogImageIndex::SogImageIndex(SogImageIndex&&) noexcept = default;
SogImageIndex& SogImageIndex::operator=(SogImageIndex&&) noexcept = default;
double SogImageIndex::cutoff() const { return impl_->cutoff; }
size_t SogImageIndex::size() const { return impl_->size; }

namespace {

// Per-thread scratch of SogOverlapEnergy: no allocation in the steady state.
struct OverlapScratch {
  ImageSogGrid grid;
  std::vector<ProjectedBlob> blobs;
  struct Pair {
    int blob, image;
    double w;  // sim x D_ij
    double a, b, d2;
    Eigen::Vector2d diff;
  };
  std::vector<Pair> pairs;
  std::vector<double> image_sum, image_df, S_m, gs_m, g_s, df_dx_m, df_dc_m;
  std::vector<Eigen::Vector2d> gm_m, g_m;
};

}  // namespace

double SogOverlapEnergy(const SogBody& sog, const Skeleton& sk, const SkeletonState& state,
                        const Camera& camera, const std::vector<ImageGaussian>& image,
                        SogSimilarity similarity, const SogEnergyOptions& o,
                        Eigen::VectorXd* gradient, std::vector<Eigen::Vector4d>* model_gradient,
                        const SogImageIndex* index) {
  if (gradient) gradient->setZero(sk.num_dofs());
  if (model_gradient) model_gradient->assign(sog.size(), Eigen::Vector4d::Zero());
  if (image.empty()) return 0;
  thread_local OverlapScratch scratch;
  OverlapScratch& s = scratch;
  const bool any_gradient = gradient || model_gradient;
  const double softness =
      similarity == SogSimilarity::kLabel ? o.clamp_softness : o.color_clamp_softness;
  const double f = 0.5 * (camera.fx + camera.fy);
  std::vector<ProjectedBlob>& blobs = s.blobs;
  blobs.clear();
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
  const size_t nb = blobs.size(), ni = image.size();
  const ImageSogGrid* grid = &s.grid;
  if (index != nullptr) {
    STAGECAP_CHECK(index->cutoff() == o.cutoff && index->size() == image.size());
    grid = &index->impl().grid;
  } else {
    s.grid.Build(image, o.cutoff);
  }
  // Model side: each model Gaussian's overlap with the silhouette (label
  // images: any image Gaussian) or with the image Gaussians of a similar
  // colour (colour images, sim-weighted), clamped at its self-overlap.
  const bool label = similarity == SogSimilarity::kLabel;
  const double w = label ? o.silhouette_weight : o.color_silhouette_weight;
  const bool model_side = w > 0;
  s.S_m.assign(nb, 0.0);
  s.gs_m.assign(nb, 0.0);
  s.gm_m.assign(nb, Eigen::Vector2d::Zero());
  s.image_sum.assign(ni, 0.0);
  s.pairs.clear();
  const double cutoff2 = o.cutoff * o.cutoff;
  // Pass 1: every (model, image) pair within the cutoff.
  for (size_t k = 0; k < nb; ++k) {
    const ProjectedBlob& mb = blobs[k];
    const SogGaussian& g = sog.gaussians[mb.index];
    const double a = mb.s * mb.s;
    grid->ForEachCandidate(mb.m, a, [&](const ImageSogGrid::Candidate& c) {
      const double b = c.b;
      const Eigen::Vector2d diff(mb.m.x() - c.x, mb.m.y() - c.y);
      const double d2 = diff.squaredNorm();
      if (d2 > cutoff2 * (a + b)) return;
      const int j = c.index;
      const ImageGaussian& img = image[j];
      double sim = 0;
      if (label) {
        sim = g.label == img.label ? 1.0 : 0.0;
      } else {
        sim = Wendland((g.color_rgb - img.color).norm() / o.color_radius);
      }
      const double model_sim = label ? 1.0 : sim;
      if (sim <= 0 && (!model_side || model_sim <= 0)) return;
      // One division per pair (1 / (a + b)); the rest are products.
      const double inv_ab = 1.0 / (a + b);
      const double D = 2 * M_PI * a * b * inv_ab * std::exp(-0.5 * d2 * inv_ab);
      if (model_side && model_sim > 0) {
        const double Dm = model_sim * D;
        s.S_m[k] += Dm;
        if (any_gradient) {
          s.gm_m[k] -= (Dm * inv_ab) * diff;
          s.gs_m[k] += Dm * (b * inv_ab / a + 0.5 * d2 * inv_ab * inv_ab) * 2 * mb.s;
        }
      }
      if (sim <= 0) return;
      s.image_sum[j] += sim * D;
      if (any_gradient) s.pairs.push_back({static_cast<int>(k), j, sim * D, a, b, d2, diff});
    });
  }
  // Pass 2: the image side's clamp per image Gaussian.
  double total_self = 0, energy = 0;
  s.image_df.assign(ni, 0.0);
  for (size_t j = 0; j < ni; ++j) {
    const double self = M_PI * image[j].sigma_px * image[j].sigma_px;  // D_jj = 2 pi b^2 / (2 b)
    total_self += self;
    double df_dself;
    energy += Clamp(s.image_sum[j], self, softness, &s.image_df[j], &df_dself);
  }
  if (total_self <= 0) return 0;
  double e_model = 0, z_model = 0;
  // Per model Gaussian: d clamp / d coverage and d clamp / d self-overlap.
  s.df_dx_m.assign(nb, 0.0);
  s.df_dc_m.assign(nb, 0.0);
  if (model_side) {
    for (size_t k = 0; k < nb; ++k) {
      const double self = M_PI * blobs[k].s * blobs[k].s;
      e_model += Clamp(s.S_m[k], self, softness, &s.df_dx_m[k], &s.df_dc_m[k]);
      z_model += self;
    }
    e_model = z_model > 0 ? e_model / z_model : 0;
  }
  if (any_gradient) {
    // Pass 3: per blob dE/dm (2) and dE/ds of the image side, before
    // normalisation. dD/dm_i = -D (m_i - m_j) / (a + b);
    // dD/da = D (b / (a (a + b)) + d2 / (2 (a + b)^2)).
    s.g_m.assign(nb, Eigen::Vector2d::Zero());
    s.g_s.assign(nb, 0.0);
    for (const OverlapScratch::Pair& t : s.pairs) {
      const double df_dsum = s.image_df[t.image];
      if (df_dsum <= 0) continue;
      const double inv_ab = 1.0 / (t.a + t.b);
      s.g_m[t.blob] -= (df_dsum * t.w * inv_ab) * t.diff;
      const double dDda = t.w * (t.b * inv_ab / t.a + 0.5 * t.d2 * inv_ab * inv_ab);
      s.g_s[t.blob] += df_dsum * dDda * 2 * std::sqrt(t.a);
    }
    // Combine per blob: (1 - w) dE_img + w dE_model (quotient rule for the
    // model side: its normaliser sum_i pi s_i^2 moves with the pose).
    for (size_t k = 0; k < nb; ++k) {
      s.g_m[k] *= (1 - w) / total_self;
      s.g_s[k] *= (1 - w) / total_self;
      if (!model_side || z_model <= 0) continue;
      const double sk_px = blobs[k].s;
      const Eigen::Vector2d dN_dm = s.df_dx_m[k] * s.gm_m[k];
      const double dN_ds = s.df_dx_m[k] * s.gs_m[k] + s.df_dc_m[k] * 2 * M_PI * sk_px;
      s.g_m[k] += w * dN_dm / z_model;
      s.g_s[k] += w * (dN_ds - e_model * 2 * M_PI * sk_px) / z_model;
    }
    const Eigen::Matrix3d R_cw = camera.cam_from_world.rotation.toRotationMatrix();
    Eigen::Matrix<double, 3, Eigen::Dynamic> J;
    for (size_t k = 0; k < nb; ++k) {
      if (s.g_m[k].isZero() && s.g_s[k] == 0) continue;
      const ProjectedBlob& mb = blobs[k];
      const SogGaussian& g = sog.gaussians[mb.index];
      // s = sigma f / z: ds/dp_cam = (0, 0, -sigma f / z^2).
      Eigen::Vector3d g_cam = mb.J_uv_cam.transpose() * s.g_m[k];
      g_cam.z() += s.g_s[k] * (-g.sigma_m * f / (mb.p_cam.z() * mb.p_cam.z()));
      const Eigen::Vector3d g_world = R_cw.transpose() * g_cam;
      if (gradient) {
        sk.PointJacobian(state, g.joint, mb.c_world, &J);
        gradient->noalias() += J.transpose() * g_world;
      }
      if (model_gradient) {
        // c = p_joint + R_joint offset; s = sigma f / z.
        (*model_gradient)[mb.index].head<3>() = state.world_R[g.joint].transpose() * g_world;
        (*model_gradient)[mb.index](3) = s.g_s[k] * f / mb.p_cam.z();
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
    // This joint's kernel: tau_k^2 and the scale (tau_k / tau)^2.
    const double tk2 = det.tau_px[k] > 0 ? det.tau_px[k] * det.tau_px[k] : tau2;
    const double scale = tk2 / tau2;
    if (!camera.ProjectWithJacobian(p, &uv, gradient ? &J_uv : nullptr)) {
      energy += c * scale;  // behind the camera: the worst this detection can cost
      continue;
    }
    const Eigen::Vector2d r = uv - det.uv[k];
    const double e2 = r.squaredNorm();
    energy += c * scale * e2 / (e2 + tk2);
    if (gradient) {
      const double drho = scale * tk2 / ((e2 + tk2) * (e2 + tk2));  // d rho / d e2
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
