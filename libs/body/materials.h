#pragma once
// Materials of the actor: label 0 is background, then skin, hair, shirt,
// trousers, shoes (and more for imported actors). Each material has a base
// colour (linear RGB in [0, 1]) and a procedural fabric texture: a woven
// pattern (twill or plain weave), fibre noise and low-frequency mottling,
// generated from a seed so that textures are reproducible without files.
// Texture coordinates are metres on the surface.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace stagecap {

enum MaterialLabel : std::uint8_t {
  kLabelBackground = 0,
  kLabelSkin = 1,
  kLabelHair = 2,
  kLabelShirt = 3,
  kLabelTrousers = 4,
  kLabelShoes = 5,
};

struct Material {
  std::uint8_t label = 0;
  std::string name;
  Eigen::Vector3d color_rgb{0.5, 0.5, 0.5};  // linear RGB, [0, 1]
  std::string pattern = "twill";             // twill | plain | knit | skin | hair | leather
  double period_m = 0.004;                   // weave period on the surface
  double contrast = 0.25;                    // pattern amplitude, [0, 1)
  std::uint32_t seed = 1;
};

// The default material table (skin, hair, shirt, trousers, shoes).
std::vector<Material> DefaultMaterials();
// Index in `materials` of a label, or -1.
int MaterialIndex(const std::vector<Material>& materials, std::uint8_t label);
// Parses "skin=#c89a7a,shirt=#3050a0" (hex sRGB) into the table; throws
// std::invalid_argument naming the bad entry.
void ApplyColorOverrides(const std::string& spec, std::vector<Material>* materials);

// A tileable texture of `material` (CV_32FC3, linear RGB) covering
// `tile_m` x `tile_m` metres at `size` x `size` pixels.
cv::Mat GenerateTexture(const Material& material, int size = 256, double tile_m = 0.128);

}  // namespace stagecap
