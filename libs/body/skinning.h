#pragma once
// Automatic linear-blend skinning by bone heat (Baran & Popovic 2007,
// "Automatic rigging and animation of 3D characters").
//
// Bones are the segments parent -> child of the skeleton at rest; a segment
// moves with its parent joint, so weights belong to joints that have
// children. Per joint j the weights w_j solve
//     (L + M H) w_j = M H p_j
// with L the cotangent Laplacian of the mesh, M the lumped (barycentric)
// vertex areas, H_ii = c / d_i^2 (d_i: distance of vertex i to its nearest
// bone) and p_j(i) = 1 when j owns vertex i's nearest bone. One sparse
// factorisation serves all joints. Simplification: the visibility test of
// the paper (nearest bone must be visible from the vertex) is replaced by a
// per-part rule: a vertex only considers bones whose segment passes within
// its part's reach (distance <= `reach_ratio` x its nearest distance), which
// holds for limbs modelled as separate closed parts and for T/A-pose meshes.
//
// Skinning: v' = sum_j w_j (R_j R0_j^T (v - p0_j) + p_j), normals likewise.

#include <array>
#include <vector>

#include <Eigen/Core>

#include "body/mesh.h"
#include "body/skeleton.h"

namespace stagecap {

inline constexpr int kMaxInfluences = 4;

struct SkinWeights {
  // Per vertex up to 4 (joint, weight) pairs, weights sorted descending,
  // summing to 1; unused slots have joint -1 and weight 0.
  std::vector<std::array<int, kMaxInfluences>> joint;
  std::vector<std::array<float, kMaxInfluences>> weight;

  int num_vertices() const { return static_cast<int>(joint.size()); }
  int Dominant(int v) const { return joint[v][0]; }
  double WeightOf(int v, int j) const;
};

struct SkinningOptions {
  double heat_constant = 1.0;  // c of the paper, > 0
  double reach_ratio = 1.1;    // bones within this factor of the nearest share it, >= 1
  double min_weight = 0.01;    // smaller weights are dropped, [0, 0.5)
  bool Check() const;
};

// A bone segment (metres, rest pose) and the joint whose transform moves it.
struct BoneSegment {
  int owner = -1;
  Eigen::Vector3d a, b;
};

// The skeleton's own segments: parent -> child, owned by the parent.
std::vector<BoneSegment> SkeletonBoneSegments(const Skeleton& skeleton);

// Throws std::runtime_error when the linear system cannot be factorised.
// `bones` defaults to SkeletonBoneSegments; a finer rig (e.g. MakeHuman's
// 163 bones, each owned by one of our joints) gives the heat a better
// geometry of the body without changing the joints it produces weights for.
SkinWeights ComputeBoneHeatWeights(const Mesh& mesh, const Skeleton& skeleton,
                                   const SkinningOptions& options = {},
                                   const std::vector<BoneSegment>& bones = {});

// Posed vertices (and normals when `normals_out` is non-null) for the FK
// state `posed`; `rest` is the FK state the mesh was modelled in.
void SkinMesh(const Mesh& mesh, const SkinWeights& weights, const SkeletonState& rest,
              const SkeletonState& posed, Eigen::Matrix3Xd* vertices_out,
              Eigen::Matrix3Xd* normals_out = nullptr);

// The closest point parameter t in [0, 1] of p on segment a-b and its distance.
double SegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                       double* t = nullptr);

}  // namespace stagecap
