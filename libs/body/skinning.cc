#include "body/skinning.h"

#include <algorithm>
#include <stdexcept>

#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <fmt/format.h>

#include "core/options.h"

namespace stagecap {

double SkinWeights::WeightOf(int v, int j) const {
  for (int k = 0; k < kMaxInfluences; ++k) {
    if (joint[v][k] == j) return weight[v][k];
  }
  return 0.0;
}

bool SkinningOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(heat_constant, 0.0);
  STAGECAP_CHECK_OPTION_GE(reach_ratio, 1.0);
  STAGECAP_CHECK_OPTION_GE(min_weight, 0.0);
  STAGECAP_CHECK_OPTION_LT(min_weight, 0.5);
  return true;
}

double SegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                       double* t_out) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  if (t_out != nullptr) *t_out = t;
  return (p - (a + t * ab)).norm();
}

std::vector<BoneSegment> SkeletonBoneSegments(const Skeleton& skeleton) {
  const SkeletonState rest = skeleton.ForwardKinematics(skeleton.RestPose());
  std::vector<BoneSegment> bones;
  for (int c = 1; c < skeleton.num_joints(); ++c) {
    const int p = skeleton.joint(c).parent;
    bones.push_back({p, rest.world_p[p], rest.world_p[c]});
  }
  return bones;
}

SkinWeights ComputeBoneHeatWeights(const Mesh& mesh, const Skeleton& skeleton,
                                   const SkinningOptions& o,
                                   const std::vector<BoneSegment>& custom_bones) {
  ThrowIfInvalid(o, "SkinningOptions");
  const int V = mesh.num_vertices();
  const std::vector<BoneSegment> bones =
      custom_bones.empty() ? SkeletonBoneSegments(skeleton) : custom_bones;
  std::vector<int> owners;
  for (const BoneSegment& b : bones) {
    if (std::find(owners.begin(), owners.end(), b.owner) == owners.end()) owners.push_back(b.owner);
  }

  // Cotangent Laplacian and lumped areas.
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::VectorXd area = Eigen::VectorXd::Zero(V);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int idx[3] = {mesh.faces(0, f), mesh.faces(1, f), mesh.faces(2, f)};
    const Eigen::Vector3d p[3] = {mesh.vertices.col(idx[0]), mesh.vertices.col(idx[1]),
                                  mesh.vertices.col(idx[2])};
    const double a2 = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (a2 < 1e-16) continue;
    for (int k = 0; k < 3; ++k) area(idx[k]) += a2 / 6.0;
    for (int k = 0; k < 3; ++k) {
      // Angle at vertex k opposes edge (k+1, k+2).
      const int i = idx[(k + 1) % 3], j = idx[(k + 2) % 3];
      const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
      const double cot = std::clamp(u.dot(v) / u.cross(v).norm(), -1e3, 1e3);
      const double w = 0.5 * cot;
      trip.emplace_back(i, j, -w);
      trip.emplace_back(j, i, -w);
      trip.emplace_back(i, i, w);
      trip.emplace_back(j, j, w);
    }
  }
  // Nearest bones and heat.
  Eigen::VectorXd heat(V);
  std::vector<std::vector<std::pair<int, double>>> nearest_owner(V);  // (owner, share)
  for (int i = 0; i < V; ++i) {
    const Eigen::Vector3d x = mesh.vertices.col(i);
    std::vector<double> d(bones.size());
    double dmin = 1e30;
    for (size_t b = 0; b < bones.size(); ++b) {
      d[b] = SegmentDistance(x, bones[b].a, bones[b].b);
      dmin = std::min(dmin, d[b]);
    }
    dmin = std::max(dmin, 1e-4);
    std::vector<int> near;
    for (size_t b = 0; b < bones.size(); ++b) {
      if (d[b] <= o.reach_ratio * dmin) near.push_back(bones[b].owner);
    }
    std::sort(near.begin(), near.end());
    near.erase(std::unique(near.begin(), near.end()), near.end());
    for (int owner : near) nearest_owner[i].push_back({owner, 1.0 / near.size()});
    heat(i) = o.heat_constant / (dmin * dmin);
    if (area(i) == 0) area(i) = 1e-8;  // isolated vertex: keep the system regular
  }
  for (int i = 0; i < V; ++i) trip.emplace_back(i, i, area(i) * heat(i));
  Eigen::SparseMatrix<double> A(V, V);
  A.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success) {
    throw std::runtime_error(
        fmt::format("bone heat: cannot factorise the {}x{} system (degenerate mesh?)", V, V));
  }
  std::vector<std::vector<std::pair<int, float>>> per_vertex(V);
  for (int owner : owners) {
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(V);
    for (int i = 0; i < V; ++i) {
      for (const auto& [j, share] : nearest_owner[i]) {
        if (j == owner) rhs(i) = area(i) * heat(i) * share;
      }
    }
    if (rhs.isZero()) continue;
    const Eigen::VectorXd w = solver.solve(rhs);
    for (int i = 0; i < V; ++i) {
      const double wi = std::clamp(w(i), 0.0, 1.0);
      if (wi >= o.min_weight) per_vertex[i].push_back({owner, static_cast<float>(wi)});
    }
  }
  SkinWeights out;
  out.joint.resize(V);
  out.weight.resize(V);
  for (int i = 0; i < V; ++i) {
    auto& list = per_vertex[i];
    if (list.empty()) list.push_back({nearest_owner[i].front().first, 1.0f});
    std::sort(list.begin(), list.end(),
              [](const auto& a, const auto& b) { return a.second > b.second; });
    list.resize(std::min<size_t>(list.size(), kMaxInfluences));
    float sum = 0;
    for (const auto& [j, w] : list) sum += w;
    for (int k = 0; k < kMaxInfluences; ++k) {
      out.joint[i][k] = k < static_cast<int>(list.size()) ? list[k].first : -1;
      out.weight[i][k] = k < static_cast<int>(list.size()) ? list[k].second / sum : 0.0f;
    }
  }
  return out;
}

void SkinMesh(const Mesh& mesh, const SkinWeights& weights, const SkeletonState& rest,
              const SkeletonState& posed, Eigen::Matrix3Xd* vertices_out,
              Eigen::Matrix3Xd* normals_out) {
  const int J = static_cast<int>(rest.world_R.size());
  std::vector<Eigen::Matrix3d> R(J);
  std::vector<Eigen::Vector3d> t(J);
  for (int j = 0; j < J; ++j) {
    R[j] = posed.world_R[j] * rest.world_R[j].transpose();
    t[j] = posed.world_p[j] - R[j] * rest.world_p[j];
  }
  const int V = mesh.num_vertices();
  vertices_out->resize(3, V);
  const bool normals = normals_out != nullptr && mesh.normals.cols() == V;
  if (normals) normals_out->resize(3, V);
  for (int i = 0; i < V; ++i) {
    Eigen::Vector3d v = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    double sum = 0;  // float weights sum to 1 only to ~1e-7: renormalise in double
    for (int k = 0; k < kMaxInfluences; ++k) {
      const int j = weights.joint[i][k];
      if (j < 0) break;
      const double w = weights.weight[i][k];
      sum += w;
      v += w * (R[j] * mesh.vertices.col(i) + t[j]);
      if (normals) n += w * (R[j] * mesh.normals.col(i));
    }
    vertices_out->col(i) = v / sum;
    if (normals) normals_out->col(i) = n.normalized();
  }
}

}  // namespace stagecap
