#include "body/sog.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "core/options.h"

namespace stagecap {

void SogBody::Centers(const SkeletonState& s, std::vector<Eigen::Vector3d>* c) const {
  c->resize(gaussians.size());
  for (size_t i = 0; i < gaussians.size(); ++i) {
    const SogGaussian& g = gaussians[i];
    (*c)[i] = s.world_p[g.joint] + s.world_R[g.joint] * g.offset_m;
  }
}

void ProjectSog(const SogBody& sog, const SkeletonState& state, const Camera& camera,
                std::vector<Gaussian2d>* out) {
  out->clear();
  const double f = 0.5 * (camera.fx + camera.fy);
  for (int i = 0; i < sog.size(); ++i) {
    const SogGaussian& g = sog.gaussians[i];
    const Eigen::Vector3d c = state.world_p[g.joint] + state.world_R[g.joint] * g.offset_m;
    const Eigen::Vector3d p_cam = camera.cam_from_world * c;
    if (p_cam.z() <= Camera::kMinDepthM) continue;
    Gaussian2d g2;
    g2.mean_px = camera.ImageFromCam(p_cam);
    g2.sigma_px = g.sigma_m * f / p_cam.z();
    g2.depth_m = p_cam.z();
    g2.label = g.label;
    g2.index = i;
    out->push_back(g2);
  }
}

cv::Mat SogCoverageMask(const std::vector<Gaussian2d>& gaussians, int width, int height) {
  std::vector<Gaussian2d> all = gaussians;
  for (Gaussian2d& g : all) g.label = 255;
  cv::Mat mask(height, width, CV_8U);
  SplatSogLabels(all, &mask);
  return mask;
}

void SplatSogLabels(const std::vector<Gaussian2d>& gaussians, cv::Mat* labels) {
  labels->setTo(0);
  std::vector<int> order(gaussians.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return gaussians[a].depth_m > gaussians[b].depth_m; });
  const int w = labels->cols, h = labels->rows;
  for (int i : order) {
    const Gaussian2d& g = gaussians[i];
    const double r = g.sigma_px, r2 = r * r;
    const int y0 = std::max(0, static_cast<int>(std::ceil(g.mean_px.y() - r)));
    const int y1 = std::min(h - 1, static_cast<int>(std::floor(g.mean_px.y() + r)));
    for (int y = y0; y <= y1; ++y) {
      const double dy = y - g.mean_px.y();
      const double half = std::sqrt(std::max(0.0, r2 - dy * dy));
      const int x0 = std::max(0, static_cast<int>(std::ceil(g.mean_px.x() - half)));
      const int x1 = std::min(w - 1, static_cast<int>(std::floor(g.mean_px.x() + half)));
      if (x0 > x1) continue;
      std::uint8_t* row = labels->ptr<std::uint8_t>(y);
      std::fill(row + x0, row + x1 + 1, g.label);
    }
  }
}

bool SogFitOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(spacing_sigmas, 0.0);
  STAGECAP_CHECK_OPTION_GT(split_ratio, 1.0);
  STAGECAP_CHECK_OPTION_GT(sigma_scale, 0.0);
  STAGECAP_CHECK_OPTION_GT(min_sigma_m, 0.0);
  STAGECAP_CHECK_OPTION_GE(max_gaussians, 0);
  return true;
}

int PullSogInside(const Mesh& volume, const Skeleton& skeleton, SogBody* sog) {
  const SkeletonState rest = skeleton.ForwardKinematics(skeleton.RestPose());
  int moved = 0;
  for (SogGaussian& g : sog->gaussians) {
    const Eigen::Vector3d c = rest.world_p[g.joint] + rest.world_R[g.joint] * g.offset_m;
    if (IsInsideMesh(volume, c)) continue;
    // Nearest point on the joint's bones (segments to its children).
    Eigen::Vector3d target = rest.world_p[g.joint];
    double best = (c - target).norm();
    for (int child : skeleton.Children(g.joint)) {
      double t = 0;
      const double d = SegmentDistance(c, rest.world_p[g.joint], rest.world_p[child], &t);
      if (d < best) {
        best = d;
        target = rest.world_p[g.joint] + t * (rest.world_p[child] - rest.world_p[g.joint]);
      }
    }
    bool placed = false;
    for (int k = 1; k <= 10 && !placed; ++k) {
      const Eigen::Vector3d p = c + 0.1 * k * (target - c);
      if (IsInsideMesh(volume, p)) {
        g.offset_m = rest.world_R[g.joint].transpose() * (p - rest.world_p[g.joint]);
        placed = true;
      }
    }
    if (!placed) g.sigma_m = -1;  // no inside point on the way to the bone: drop it
    ++moved;
  }
  sog->gaussians.erase(std::remove_if(sog->gaussians.begin(), sog->gaussians.end(),
                                      [](const SogGaussian& g) { return g.sigma_m < 0; }),
                       sog->gaussians.end());
  return moved;
}

void RelabelSog(const Mesh& mesh, const SkeletonState& rest, const std::vector<Material>& materials,
                SogBody* sog) {
  std::vector<int> vertex_label(mesh.num_vertices(), -1);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) vertex_label[mesh.faces(k, f)] = mesh.face_label[f];
  }
  std::vector<Eigen::Vector3d> centres;
  sog->Centers(rest, &centres);
  for (int i = 0; i < sog->size(); ++i) {
    double best = 1e30;
    int label = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      if (vertex_label[v] < 0) continue;
      const double d = (mesh.vertices.col(v) - centres[i]).squaredNorm();
      if (d < best) {
        best = d;
        label = vertex_label[v];
      }
    }
    SogGaussian& g = sog->gaussians[i];
    g.label = static_cast<std::uint8_t>(label);
    const int m = MaterialIndex(materials, g.label);
    if (m >= 0) g.color_rgb = materials[m].color_rgb;
  }
}

namespace {
SogBody FitSogOnce(const Mesh& mesh, const SkinWeights& weights, const Skeleton& skeleton,
                   const std::vector<Material>& materials, const SogFitOptions& o);
}  // namespace

SogBody FitSogToMesh(const Mesh& mesh, const SkinWeights& weights, const Skeleton& skeleton,
                     const std::vector<Material>& materials, const SogFitOptions& options) {
  ThrowIfInvalid(options, "SogFitOptions");
  SogFitOptions o = options;
  SogBody sog = FitSogOnce(mesh, weights, skeleton, materials, o);
  for (int round = 0; o.max_gaussians > 0 && sog.size() > o.max_gaussians && round < 8; ++round) {
    o.spacing_sigmas *= 1.15;
    sog = FitSogOnce(mesh, weights, skeleton, materials, o);
  }
  return sog;
}

namespace {
SogBody FitSogOnce(const Mesh& mesh, const SkinWeights& weights, const Skeleton& skeleton,
                   const std::vector<Material>& materials, const SogFitOptions& o) {
  const SkeletonState rest = skeleton.ForwardKinematics(skeleton.RestPose());
  // Per-vertex label (from adjacent faces) for section labels and colours.
  std::vector<std::map<int, int>> vertex_labels(mesh.num_vertices());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) vertex_labels[mesh.faces(k, f)][mesh.face_label[f]]++;
  }
  auto vertex_label = [&](int v) {
    int best = 0, count = -1;
    for (const auto& [l, c] : vertex_labels[v]) {
      if (c > count) {
        best = l;
        count = c;
      }
    }
    return static_cast<std::uint8_t>(best);
  };
  struct Bone {
    int owner, child;
  };
  std::vector<Bone> bones;
  for (int c = 1; c < skeleton.num_joints(); ++c) bones.push_back({skeleton.joint(c).parent, c});
  // Joints with several child bones (pelvis: spine and hips; chest: neck and
  // clavicles) have one main bone, the one continuing the incoming direction
  // (up for the root). The others are short lateral connectors: sections
  // across them would cut the torso sideways, so their vertices go to the
  // main bone.
  std::vector<int> main_bone(skeleton.num_joints(), -1);
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const int p = skeleton.joint(j).parent;
    const Eigen::Vector3d in =
        p >= 0 && (rest.world_p[j] - rest.world_p[p]).norm() > 1e-9
            ? Eigen::Vector3d((rest.world_p[j] - rest.world_p[p]).normalized())
            : Eigen::Vector3d::UnitZ();
    double best = -2;
    for (size_t b = 0; b < bones.size(); ++b) {
      if (bones[b].owner != j) continue;
      const Eigen::Vector3d d = rest.world_p[bones[b].child] - rest.world_p[j];
      const double score = d.norm() > 1e-9 ? d.normalized().dot(in) : -1;
      if (score > best) {
        best = score;
        main_bone[j] = static_cast<int>(b);
      }
    }
  }
  std::vector<std::vector<int>> bone_vertices(bones.size());
  std::vector<bool> is_main(bones.size(), false);
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    if (main_bone[j] >= 0) is_main[main_bone[j]] = true;
  }
  const bool by_geometry = o.assign_by_geometry;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const int owner = weights.Dominant(v);
    double best = 1e30;
    int best_bone = -1;
    for (size_t b = 0; b < bones.size(); ++b) {
      if (by_geometry ? !is_main[b] : bones[b].owner != owner) continue;
      const double d = SegmentDistance(mesh.vertices.col(v), rest.world_p[bones[b].owner],
                                       rest.world_p[bones[b].child]);
      if (d < best) {
        best = d;
        best_bone = static_cast<int>(b);
      }
    }
    if (best_bone >= 0 && !by_geometry) best_bone = main_bone[owner];
    if (best_bone >= 0) bone_vertices[best_bone].push_back(v);
  }

  SogBody sog;
  for (size_t b = 0; b < bones.size(); ++b) {
    const auto& verts = bone_vertices[b];
    if (verts.size() < 8) continue;
    const Eigen::Vector3d a = rest.world_p[bones[b].owner], e = rest.world_p[bones[b].child];
    const double len = (e - a).norm();
    if (len < 1e-6) continue;
    const Eigen::Vector3d dir = (e - a) / len;
    // Section frame perpendicular to the bone.
    Eigen::Vector3d u = dir.cross(Eigen::Vector3d::UnitZ());
    if (u.norm() < 0.3) u = dir.cross(Eigen::Vector3d::UnitX());
    u.normalize();
    const Eigen::Vector3d w = dir.cross(u);
    std::vector<double> s(verts.size());
    std::vector<Eigen::Vector2d> radial(verts.size());
    double s_min = 1e30, s_max = -1e30;
    for (size_t i = 0; i < verts.size(); ++i) {
      const Eigen::Vector3d d = mesh.vertices.col(verts[i]) - a;
      s[i] = d.dot(dir);
      radial[i] = Eigen::Vector2d(d.dot(u), d.dot(w));
      s_min = std::min(s_min, s[i]);
      s_max = std::max(s_max, s[i]);
    }
    // Section statistics around position t (window half-width h).
    struct Section {
      Eigen::Vector2d centre;
      Eigen::Vector2d major;
      double a = 0, b = 0;  // semi-axes
      std::uint8_t label = 0;
      Eigen::Vector3d color = Eigen::Vector3d::Constant(0.5);
      int count = 0;
    };
    auto section = [&](double t, double h) {
      Section sec;
      std::vector<int> idx;
      for (size_t i = 0; i < verts.size(); ++i) {
        if (std::abs(s[i] - t) <= h) idx.push_back(static_cast<int>(i));
      }
      sec.count = static_cast<int>(idx.size());
      if (idx.size() < 6) return sec;
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      for (int i : idx) c += radial[i];
      c /= idx.size();
      Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
      for (int i : idx) cov += (radial[i] - c) * (radial[i] - c).transpose();
      cov /= idx.size();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
      // Points on an ellipse boundary: std along an axis = semi-axis / sqrt(2).
      sec.a = std::sqrt(2 * std::max(es.eigenvalues()(1), 0.0));
      sec.b = std::sqrt(2 * std::max(es.eigenvalues()(0), 0.0));
      sec.major = es.eigenvectors().col(1);
      sec.centre = c;
      std::map<int, int> votes;
      for (int i : idx) votes[vertex_label(verts[i])]++;
      int best = -1;
      for (const auto& [l, n] : votes) {
        if (n > best) {
          best = n;
          sec.label = static_cast<std::uint8_t>(l);
        }
      }
      const int m = MaterialIndex(materials, sec.label);
      if (m >= 0) sec.color = materials[m].color_rgb;
      return sec;
    };
    // Rows evenly spaced along the bone, about spacing_sigmas x the median
    // half-thickness apart, the end rows one half-thickness in from the ends.
    const Section mid = section(0.5 * (s_min + s_max), 0.25 * (s_max - s_min) + 0.01);
    const double r = std::max(o.min_sigma_m, mid.b);
    const double step = o.spacing_sigmas * r;
    const double t0 = s_min + 0.6 * r, t1 = s_max - 0.6 * r;
    const int rows = t1 > t0 ? std::max(1, static_cast<int>(std::round((t1 - t0) / step)) + 1) : 1;
    std::vector<std::pair<double, Section>> placed;
    for (int k = 0; k < rows; ++k) {
      const double tt = rows == 1 ? 0.5 * (s_min + s_max) : t0 + (t1 - t0) * k / (rows - 1);
      const double h = rows == 1 ? 0.5 * (s_max - s_min) : 0.5 * (t1 - t0) / (rows - 1) + 0.005;
      Section sec = section(tt, h);
      if (sec.count >= 6) placed.push_back({tt, sec});
    }
    for (const auto& [tt, sec] : placed) {
      // Wide sections (the torso) get several Gaussians side by side; narrow
      // elongated ones (hands, feet) one Gaussian of the mean half-width.
      // A section much flatter than any body part (b < a / 4) is a partial
      // ring, not a wide part: it is not split.
      const bool split = sec.a > o.split_ratio * sec.b && sec.b > 0.25 * sec.a &&
                         2 * sec.a >= o.min_split_width_m && sec.count >= 12;
      const int n = split ? std::clamp(static_cast<int>(std::ceil(sec.a / sec.b - 0.25)), 2, 3) : 1;
      const double half = split ? sec.b : std::sqrt(sec.a * sec.b);
      const double sigma = std::max(o.min_sigma_m, o.sigma_scale * half);
      for (int k = 0; k < n; ++k) {
        const double along = n == 1 ? 0.0 : -(sec.a - sec.b) + 2 * (sec.a - sec.b) * k / (n - 1);
        const Eigen::Vector2d r = sec.centre + along * sec.major;
        const Eigen::Vector3d c_world = a + tt * dir + r.x() * u + r.y() * w;
        SogGaussian g;
        g.joint = bones[b].owner;
        g.offset_m = rest.world_R[g.joint].transpose() * (c_world - rest.world_p[g.joint]);
        g.sigma_m = sigma;
        g.label = sec.label;
        g.color_rgb = sec.color;
        sog.gaussians.push_back(g);
      }
    }
  }
  return sog;
}

}  // namespace

}  // namespace stagecap
