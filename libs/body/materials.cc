#include "body/materials.h"

#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "body/render.h"

namespace stagecap {

std::vector<Material> DefaultMaterials() {
  return {
      {kLabelSkin, "skin", {0.62, 0.40, 0.30}, "skin", 0.01, 0.08, 11},
      {kLabelHair, "hair", {0.10, 0.06, 0.04}, "hair", 0.0015, 0.45, 12},
      {kLabelShirt, "shirt", {0.65, 0.12, 0.10}, "knit", 0.003, 0.28, 13},
      {kLabelTrousers, "trousers", {0.10, 0.16, 0.38}, "twill", 0.004, 0.30, 14},
      {kLabelShoes, "shoes", {0.85, 0.82, 0.75}, "leather", 0.02, 0.12, 15},
  };
}

int MaterialIndex(const std::vector<Material>& materials, std::uint8_t label) {
  for (size_t i = 0; i < materials.size(); ++i) {
    if (materials[i].label == label) return static_cast<int>(i);
  }
  return -1;
}

void ApplyColorOverrides(const std::string& spec, std::vector<Material>* materials) {
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    const std::string name = item.substr(0, eq);
    const std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
    Material* m = nullptr;
    for (auto& mat : *materials) {
      if (mat.name == name) m = &mat;
    }
    if (m == nullptr)
      throw std::invalid_argument(fmt::format("--colors: unknown material '{}'", name));
    if (value.size() != 7 || value[0] != '#') {
      throw std::invalid_argument(
          fmt::format("--colors: {}: expected #rrggbb, got '{}'", name, value));
    }
    unsigned rgb = 0;
    try {
      rgb = std::stoul(value.substr(1), nullptr, 16);
    } catch (const std::exception&) {
      throw std::invalid_argument(
          fmt::format("--colors: {}: expected #rrggbb, got '{}'", name, value));
    }
    m->color_rgb = {SrgbToLinear(((rgb >> 16) & 255) / 255.0),
                    SrgbToLinear(((rgb >> 8) & 255) / 255.0), SrgbToLinear((rgb & 255) / 255.0)};
  }
}

cv::Mat GenerateTexture(const Material& m, int size, double tile_m) {
  std::mt19937 rng(m.seed);
  std::normal_distribution<float> n01(0.f, 1.f);
  // Fibre noise (per pixel) and mottling (blurred noise), both tileable
  // because the blur wraps around.
  cv::Mat fibre(size, size, CV_32F), mottle(size, size, CV_32F);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      fibre.at<float>(y, x) = n01(rng);
      mottle.at<float>(y, x) = n01(rng);
    }
  // Blur with wrap-around (GaussianBlur has no BORDER_WRAP): pad, blur, crop.
  auto wrap_blur = [size](cv::Mat& m, double sigma) {
    const int pad = std::min(size, static_cast<int>(std::ceil(3 * sigma)) + 1);
    cv::Mat padded;
    cv::copyMakeBorder(m, padded, pad, pad, pad, pad, cv::BORDER_WRAP);
    cv::GaussianBlur(padded, padded, cv::Size(0, 0), sigma, sigma);
    m = padded(cv::Rect(pad, pad, size, size)).clone();
  };
  wrap_blur(fibre, 0.7);
  wrap_blur(mottle, size / 16.0);
  cv::normalize(mottle, mottle, -1, 1, cv::NORM_MINMAX);
  // Integer number of pattern periods per tile keeps the weave tileable.
  const double periods = std::max(1.0, std::round(tile_m / m.period_m));
  cv::Mat tex(size, size, CV_32FC3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double u = periods * x / size, v = periods * y / size;  // pattern cells
      double pattern = 0;
      if (m.pattern == "twill") {
        pattern = std::sin(2 * M_PI * (u + v)) * 0.7 + 0.3 * std::sin(2 * M_PI * 4 * u);
      } else if (m.pattern == "plain") {
        pattern = std::sin(2 * M_PI * u) * std::sin(2 * M_PI * v);
      } else if (m.pattern == "knit") {
        pattern = std::abs(std::sin(M_PI * (u + 0.5 * std::abs(std::sin(M_PI * v))))) * 2 - 1;
      } else if (m.pattern == "hair") {
        pattern = std::sin(2 * M_PI * u + 3 * mottle.at<float>(y, x));
      } else {  // skin, leather: no weave, only grain
        pattern = 0;
      }
      const double g = 1.0 + m.contrast * (0.6 * pattern + 0.5 * fibre.at<float>(y, x)) +
                       0.5 * m.contrast * mottle.at<float>(y, x);
      cv::Vec3f c;
      for (int k = 0; k < 3; ++k)
        c[k] = static_cast<float>(std::clamp(m.color_rgb(k) * g, 0.0, 1.0));
      tex.at<cv::Vec3f>(y, x) = c;
    }
  }
  return tex;
}

}  // namespace stagecap
