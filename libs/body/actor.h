#pragma once
// Actor: everything stagecap knows about one performer — skeleton (bone
// lengths and joint limits), skinned material-labelled mesh, material table
// (colours and generated fabric textures), SoG body, and a reduced mesh for
// fast label rendering.
//
// Actor file (YAML, `stagecap_actor: 1`): name, skeleton (the layout of
// config/actor/skeleton.yaml, with the actor's own offsets), materials,
// gaussians (joint, offset_m in the joint frame, sigma_m, label, color),
// sog_refined (optional, true once the Gaussians were refined against the
// mesh by tracking/sog_refine.h), and
// file references relative to the YAML: mesh (OBJ, labels as `usemtl
// label_<n>`), weights (text: one line per vertex, "joint weight" pairs), and
// optionally the reduced mesh and its weights. Textures are regenerated from
// the materials' seeds on load.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/body_mesh.h"
#include "body/materials.h"
#include "body/mesh.h"
#include "body/render.h"
#include "body/skeleton.h"
#include "body/skinning.h"
#include "body/sog.h"

namespace stagecap {

struct PosedMesh {
  Eigen::Matrix3Xd vertices;
  Eigen::Matrix3Xd normals;
};

struct Actor {
  std::string name = "default";
  Skeleton skeleton = Skeleton::Default();
  Mesh mesh;
  SkinWeights weights;
  Mesh low_res_mesh;  // may be empty
  SkinWeights low_res_weights;
  std::vector<Material> materials;
  SogBody sog;
  // True once `sog` was refined against the mesh (tracking/sog_refine.h);
  // body/ only fits it geometrically (FitSogToMesh).
  bool sog_refined = false;
  std::vector<cv::Mat> textures;              // indexed by label; built by GenerateTextures
  std::vector<Eigen::Vector3d> label_colors;  // indexed by label

  int MaxLabel() const;
  void GenerateTextures();
  // Skins `mesh` (or the reduced mesh) for an FK state.
  void PoseMesh(const SkeletonState& state, PosedMesh* out, bool low_res = false) const;
  // The same with the rest pose's FK state given (skeleton.ForwardKinematics(
  // skeleton.RestPose())), for callers that pose many times.
  void PoseMesh(const SkeletonState& state, const SkeletonState& rest, PosedMesh* out,
                bool low_res = false) const;
  MeshView View(const PosedMesh& posed, bool low_res = false) const;
};

struct DefaultActorOptions {
  BodyMeshOptions mesh;
  BodyMeshOptions low_res_mesh = LowResBodyMeshOptions();
  SkinningOptions skinning;
  SogFitOptions sog;
  double height_scale = 1.0;  // scales the default skeleton (1.0 = 1.77 m to the head top), > 0
  // Replaces the default skeleton (e.g. bone lengths fitted to a person);
  // height_scale applies on top. Must have the default's joints and DOFs.
  std::optional<Skeleton> skeleton;
  std::string colors;  // "skin=#c89a7a,shirt=#3050a0"
  bool Check() const;
};

// Generates the default actor (no outside assets).
Actor BuildDefaultActor(const DefaultActorOptions& options = {});

// How well the SoG matches the rendered actor: over every pose and camera,
// the worst share of silhouette pixels covered by the SoG (SogCoverageMask)
// and the worst share of SoG pixels outside the silhouette.
struct SogCoverage {
  double worst_coverage = 1.0;
  double worst_spill = 0.0;
};
SogCoverage MeasureSogCoverage(const Actor& actor, const std::vector<Eigen::VectorXd>& poses,
                               const std::vector<Camera>& cameras);

// Writes <path> plus <stem>_mesh.obj, <stem>_weights.txt (and _lowres files).
// Throws std::runtime_error naming the file.
void SaveActor(const Actor& actor, const std::filesystem::path& path);
// Throws std::runtime_error naming the file and field.
Actor LoadActor(const std::filesystem::path& path);

}  // namespace stagecap
