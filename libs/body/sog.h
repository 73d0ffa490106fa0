#pragma once
// Sums-of-Gaussians (SoG) body (Stoll et al., ICCV 2011): isotropic 3D
// Gaussians rigidly attached to joints. Gaussian i has centre
// c_i = p_world[j] + R_world[j] offset_i, standard deviation sigma_i (metres),
// a material label and a mean colour. It stands for a ball of radius sigma:
// the SoG "covers" a pixel within sigma_px of some projected centre (the
// union of the projected balls). The summed density is not used for coverage
// because Gaussians behind each other add up and inflate it with the view.
//
// Projection (pinhole, as the tracker uses it): mu = the camera projection of
// c (with distortion), sigma_px = sigma * f / depth with f = (fx + fy) / 2.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/materials.h"
#include "body/mesh.h"
#include "body/skeleton.h"
#include "body/skinning.h"
#include "core/camera.h"

namespace stagecap {

struct SogGaussian {
  int joint = 0;
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();  // joint frame, from the joint
  double sigma_m = 0.05;
  std::uint8_t label = 0;
  Eigen::Vector3d color_rgb = Eigen::Vector3d::Constant(0.5);
};

struct SogBody {
  std::vector<SogGaussian> gaussians;
  int size() const { return static_cast<int>(gaussians.size()); }
  void Centers(const SkeletonState& state, std::vector<Eigen::Vector3d>* centers_world) const;
};

struct Gaussian2d {
  Eigen::Vector2d mean_px;
  double sigma_px = 0;
  double depth_m = 0;  // camera z of the centre
  std::uint8_t label = 0;
  int index = -1;  // into SogBody::gaussians
};

// Gaussians in front of the camera, in SogBody order.
void ProjectSog(const SogBody& sog, const SkeletonState& state, const Camera& camera,
                std::vector<Gaussian2d>* out);

// CV_8U mask (255 = covered): the union of the projected discs defined above.
cv::Mat SogCoverageMask(const std::vector<Gaussian2d>& gaussians, int width, int height);

// Fast label map (CV_8U): each Gaussian splats a disc of radius sigma_px with
// its label, nearest last (painter's order). For the pose prior, which renders
// many maps per frame at low resolution.
void SplatSogLabels(const std::vector<Gaussian2d>& gaussians, cv::Mat* labels);

struct SogFitOptions {
  double spacing_sigmas = 1.7;  // row spacing along a bone, in median half-thicknesses, > 0
  double split_ratio =
      1.3;  // cross-sections wider than this (major/minor) get several Gaussians, > 1
  double min_split_width_m = 0.15;  // ... when at least this wide (torso, not hands), >= 0
  double sigma_scale =
      1.05;  // sigma = scale x section half-thickness (fills the gaps between rows), > 0
  double min_sigma_m = 0.028;  // > 0
  // Budget: while the fit has more Gaussians, rows are spread further apart
  // (spacing x 1.15 per round, at most 8 rounds). 0 = no budget.
  int max_gaussians = 80;
  // Vertices feed the sections of the nearest main bone (true) or of the main
  // bone of their dominant skinning joint (false).
  bool assign_by_geometry = false;
  bool Check() const;
};

// Fits Gaussians to the mesh volume bone by bone: vertices are assigned to the
// nearest bone of their dominant joint; along each bone, cross-sections give
// the centre (centroid of the section, so off-axis flesh like the torso is
// followed), the half-thickness (sigma) and the width (split into several
// Gaussians side by side where wide); label and colour from the section's faces.
SogBody FitSogToMesh(const Mesh& mesh, const SkinWeights& weights, const Skeleton& skeleton,
                     const std::vector<Material>& materials, const SogFitOptions& options = {});

// Moves centres that lie outside the closed surface `volume` towards the
// nearest point of their joint's bones until they are inside (thin, spread
// parts such as fingers can put a section centroid between them); a centre
// with no inside point on that way is removed. Returns the number moved or
// removed.
int PullSogInside(const Mesh& volume, const Skeleton& skeleton, SogBody* sog);

// Gives every Gaussian the label and colour of the nearest labelled vertex of
// `mesh` (e.g. the dressed mesh when the SoG was fitted to the bare body).
void RelabelSog(const Mesh& mesh, const SkeletonState& rest, const std::vector<Material>& materials,
                SogBody* sog);

}  // namespace stagecap
