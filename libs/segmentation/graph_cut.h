#pragma once
// Multi-label grid graph cuts: minimises
//   E(l) = sum_p D_p(l_p) + sum_{p~q} w_pq [l_p != l_q]
// on a 4-connected H x W grid (contrast-sensitive Potts when w_pq comes from
// the image). Two labels: one exact s-t cut. More: alpha-expansion (Boykov,
// Veksler, Zabih 2001), within 2x the optimum for Potts. The max-flow solver
// is OpenCV's cv::detail::GCGraph (BSD/Apache licensed Boykov-Kolmogorov);
// GPL libmaxflow is not used.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace stagecap {

// A data cost at or above this marks a label as impossible at a pixel: the
// expansion of that label never touches the pixel (smaller graphs).
inline constexpr float kForbiddenCost = 1e9f;

struct GridEnergy {
  int width = 0, height = 0, num_labels = 0;
  std::vector<float> data;        // (y * width + x) * num_labels + l
  std::vector<float> horizontal;  // weight between (x, y) and (x + 1, y): y * (width - 1) + x
  std::vector<float> vertical;    // weight between (x, y) and (x, y + 1): y * width + x
  float Data(int p, int l) const { return data[static_cast<size_t>(p) * num_labels + l]; }
  double Evaluate(const std::vector<std::uint8_t>& labels) const;
};

struct GraphCutOptions {
  int max_cycles = 2;  // alpha-expansion sweeps over all labels, >= 1
  // Labels never expanded (e.g. materials without an appearance model); empty = none.
  std::vector<bool> skip_label;
  bool Check() const;
};

struct GraphCutResult {
  std::vector<std::uint8_t> labels;  // y * width + x
  double energy = 0;
  int cycles = 0;
};

GraphCutResult MinimizeGridEnergy(const GridEnergy& energy, const GraphCutOptions& options = {});

}  // namespace stagecap
