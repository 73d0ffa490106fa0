#pragma once
// The studio room around the actor: a floor (z = 0) and four walls,
// tessellated into cells of at most `cell_m` so that the camera distortion
// stays accurate on large surfaces, with procedural or image textures.
// Label 0 (background) everywhere.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "body/actor.h"
#include "body/mesh.h"
#include "body/render.h"
#include "sim/scenario.h"

namespace stagecap {

struct RoomSurface {
  Mesh mesh;
  std::vector<cv::Mat> textures;  // index 0: this surface's texture (CV_32FC3, linear RGB)
  double texture_tile_m = 1.0;    // metres covered by one texture tile
  // The surface as drawn; `posed` replaces the vertices and normals of a
  // surface that moves (distractors).
  MeshView View(const PosedMesh* posed = nullptr) const;
};

// Throws ConfigError when an image cannot be read.
std::vector<RoomSurface> BuildRoom(const ScenarioRoom& room, std::uint64_t seed,
                                   double cell_m = 0.5);

// A closed box (outward normals, uv in metres) centred at the origin, sitting
// on z = 0.
Mesh BoxMesh(const Eigen::Vector3d& size_m);

// A tileable texture for a surface spec.
cv::Mat GenerateSurfaceTexture(const SurfaceSpec& spec, std::uint64_t seed, int size = 512);

}  // namespace stagecap
