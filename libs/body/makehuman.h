#pragma once
// Import of MakeHuman exports (CC0 assets of makehumancommunity): the base
// mesh `base.obj` (its `body` group), the skeleton `default.mhskel` (joint
// centres as means of the vertices of MakeHuman's joint-* helper groups) and
// clothes / hair / eyebrows bound to the base mesh by `.mhclo` files (every
// asset vertex = weighted base vertices + scaled offset; `delete_verts`
// hides base vertices under the clothes).
//
// Conventions converted: MakeHuman is y-up, decimetres, facing +z with the
// actor's left at +x; stagecap is z-up, metres, facing +y, left at -x, feet
// on z = 0. Our skeleton's joints are placed at MakeHuman joint centres (its
// rest pose, A-pose arms, becomes the actor's rest pose). Labels: skin (body),
// hair (hair, eyebrows), shirt / trousers (the suit, split at the waist),
// shoes. Skin weights are computed by bone heat, not read; MakeHuman's own
// weights (`default_weights.mhw`) are only a reference to compare against.
// The SoG is fitted to the closed skin (labels from the clothes over it); the
// reduced mesh for fast label maps is the parametric body (body_mesh.h) built
// around the imported skeleton.

#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "body/actor.h"

namespace stagecap {

struct MakeHumanOptions {
  // Asset folders under <dir>/assets, each holding <name>.obj and <name>.mhclo.
  std::vector<std::string> assets = {"clothes/male_casualsuit01", "clothes/shoes01", "hair/short02",
                                     "eyebrows/eyebrow001"};
  std::string colors;  // material colour overrides, see ApplyColorOverrides
  SkinningOptions skinning;
  // The SoG is fitted to the bare skin but must cover the loose suit over it:
  // sections are taken across the nearest main bone (MakeHuman's finer
  // weights split the torso front/back between joints), rows are denser and
  // sigma is 1.26 x the skin half-thickness (measured: 79 Gaussians covering
  // 90.4% of the dressed silhouette with 9.8% spill, see makehuman_test.cc).
  SogFitOptions sog = [] {
    SogFitOptions s;
    s.assign_by_geometry = true;
    s.sigma_scale = 1.26;
    s.spacing_sigmas = 1.4;
    return s;
  }();
  bool Check() const;
};

// One .mhclo file: an asset's vertices bound to the base mesh.
struct Mhclo {
  std::string obj_file;  // the asset's mesh, relative to the .mhclo
  struct Binding {
    std::array<int, 3> v{};  // base-mesh vertices
    std::array<double, 3> w{};
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // scaled by `scale`
  };
  std::vector<Binding> bindings;  // one per asset vertex
  std::array<std::array<double, 3>, 3> scale{};  // x, y, z: v1, v2, reference
  std::vector<int> delete_verts;
};
// Throws std::runtime_error naming the file and line (a vertex the base mesh
// of num_base_vertices does not have, a malformed binding ...).
Mhclo ReadMhclo(const std::filesystem::path& path, int num_base_vertices);

struct MakeHumanImport {
  Actor actor;
  // The complete (closed) skin surface, hidden parts included: the volume the
  // Gaussians must lie in.
  Mesh body_surface;
  // For each vertex of actor.mesh: its index in base.obj, or -1 for asset vertices.
  std::vector<int> base_vertex;
  // Per base.obj vertex, MakeHuman's dominant bone (from default_weights.mhw)
  // mapped to our joint, -1 where the file has no weight.
  std::vector<int> reference_dominant_joint;
};

// Throws MeshError / std::runtime_error naming the file and line or field.
MakeHumanImport ImportMakeHuman(const std::filesystem::path& dir,
                                const MakeHumanOptions& options = {});

// Our joint for a MakeHuman bone of default.mhskel (by segment ownership;
// facial and finger bones go to head / wrist through their parents).
int MakeHumanBoneToJoint(const std::string& bone, const std::map<std::string, std::string>& parents,
                         const Skeleton& skeleton);

}  // namespace stagecap
