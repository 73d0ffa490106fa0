#pragma once
// CPU renderer: z-buffered triangle rasterisation of posed meshes into a
// calibrated camera (with its distortion), producing
//   colour  CV_32FC3, linear RGB (albedo from per-material textures, lit by
//           ambient + directional / point / spot lights, Lambert),
//   labels  CV_8U, material label of the nearest surface (0 = nothing),
//   depth   CV_32F, camera z in metres (+inf where nothing was drawn).
// Vertices are projected with the full camera model and triangles are
// rasterised linearly in the distorted image (exact for small triangles;
// tessellate large ones). Triangles crossing the near plane are clipped in
// camera space. Interpolation is perspective-correct. Back faces are culled
// when `cull_back_faces` (closed meshes). Pixel centres are at integer
// coordinates (OpenCV convention), sampled once per pixel.

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace stagecap {

struct Light {
  enum class Type { kDirectional, kPoint, kSpot };
  Type type = Type::kDirectional;
  Eigen::Vector3d color_rgb = Eigen::Vector3d::Ones();  // linear RGB
  double intensity = 1.0;
  Eigen::Vector3d direction_world =
      -Eigen::Vector3d::UnitZ();  // light travel direction (directional, spot)
  Eigen::Vector3d position_world = Eigen::Vector3d(0, 0, 3);  // point, spot
  double range_m = 0;  // point/spot: intensity / (1 + (d / range)^2); 0 = no falloff
  double spot_inner_deg = 15, spot_outer_deg = 25;
};

struct Lighting {
  Eigen::Vector3d ambient_rgb = Eigen::Vector3d::Constant(0.35);
  std::vector<Light> lights;
  // The radiance reaching a surface point with unit normal n.
  Eigen::Vector3d Irradiance(const Eigen::Vector3d& p_world, const Eigen::Vector3d& n_world) const;
};

struct RenderTarget {
  cv::Mat color;   // CV_32FC3 (empty: not rendered)
  cv::Mat labels;  // CV_8U
  cv::Mat depth;   // CV_32F
  // Optional G-buffer (EnableGBuffer): when present, colour rendering stores
  // albedo, world position and normal per pixel instead of shading, so static
  // geometry can be rasterised once and shaded under changing light
  // (ShadeGBuffer).
  cv::Mat albedo, position, normal;  // CV_32FC3
  void EnableGBuffer();              // after Reset with colour
  // Allocates the requested buffers and clears them (colour to `background`).
  void Reset(int width, int height, bool with_color, bool with_labels,
             const cv::Vec3f& background = cv::Vec3f(0, 0, 0));
};

struct MeshView {
  const Eigen::Matrix3Xd* vertices_world = nullptr;       // 3 x V, required
  const Eigen::Matrix3Xd* normals_world = nullptr;        // 3 x V, for shading
  const Eigen::Matrix2Xd* uvs_m = nullptr;                // 2 x V, for textures
  const Eigen::Matrix3Xi* faces = nullptr;                // 3 x F, required
  const std::vector<std::uint8_t>* face_label = nullptr;  // F, required for labels
  // Texture (CV_32FC3, tileable, covering texture_tile_m) per label; a label
  // without a texture uses `flat_color` per label or grey.
  const std::vector<cv::Mat>* textures = nullptr;
  double texture_tile_m = 0.128;
  const std::vector<Eigen::Vector3d>* flat_color = nullptr;  // per label
  bool cull_back_faces = true;
  // >= 0: write this label instead of the faces' (textures still follow the
  // faces' labels), e.g. 0 for a bystander that is background.
  int label_override = -1;
};

// Draws `mesh` into `target` (z-tested against what is already there, so
// several meshes compose). Buffers that are empty in `target` are skipped.
void RenderMesh(const Camera& camera, const MeshView& mesh, const Lighting& lighting,
                RenderTarget* target);

// Labels and depth only, for many renders of a small mesh (the pose prior),
// in two steps so a caller can use the projections (e.g. for bounds):
// ProjectMeshVertices projects every vertex once (RenderMesh projects per
// triangle) and returns false when one is nearer than 0.01 m (RenderMesh
// clips those triangles: call it instead); RasterizeMeshLabels then draws
// the same pixels, labels and depths as RenderMesh. `target` (Reset with
// labels, without colour) holds the window of the camera's image whose
// top-left pixel is `origin_px`, so a small box of a large image costs only
// its pixels.
struct ProjectedVertices {
  std::vector<Eigen::Vector2d> uv;  // pixels
  std::vector<double> inv_z;        // 1 / camera depth
};
bool ProjectMeshVertices(const Camera& camera, const Eigen::Matrix3Xd& vertices_world,
                         ProjectedVertices* out);
void RasterizeMeshLabels(const Camera& camera, const MeshView& mesh,
                         const ProjectedVertices& projected, cv::Point origin_px,
                         RenderTarget* target);

// Shades a G-buffer (Lambert, the same light model as RenderMesh) into `color`.
void ShadeGBuffer(const RenderTarget& gbuffer, const Lighting& lighting, cv::Mat* color);

// Linear RGB float -> 8-bit sRGB BGR for PNGs.
cv::Mat ToSrgb8(const cv::Mat& linear_rgb);
// One sRGB-encoded channel value in [0, 1] -> linear (the inverse of ToSrgb8's curve).
double SrgbToLinear(double srgb);
// The same for every 8-bit value (index v = v / 255): fetch once, index per pixel.
const std::array<double, 256>& SrgbByteToLinearTable();
// A label map in false colours (BGR) for viewing.
cv::Mat ColorizeLabels(const cv::Mat& labels);

}  // namespace stagecap
