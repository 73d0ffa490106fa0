#pragma once
// Multi-label grid graph cuts: minimises
//   E(l) = sum_p D_p(l_p) + sum_{p~q} w_pq [l_p != l_q]
// on a 4-connected H x W grid (contrast-sensitive Potts when w_pq comes from
// the image). Two labels: one exact s-t cut. More: alpha-expansion (Boykov,
// Veksler, Zabih 2001), within 2x the optimum for Potts. The max-flow solver
// is max_flow.h's Boykov-Kolmogorov for degree-4 graphs (our own; its test
// checks it against OpenCV's cv::detail::GCGraph and brute force); GPL
// libmaxflow is not used.
//
// Only the uncertain band is solved: a pixel whose cheapest label beats every
// other by more than the weights of its edges that could disagree is fixed
// at that label first (an exact reduction: some optimal labelling agrees
// with every fixed pixel; graph_cut.cc), and the expansions run over the
// remaining free pixels with the fixed ones as constants. Each expansion of
// alpha also leaves out the free pixels where alpha is forbidden or dearer
// than their label by more than all their edge weights (no optimal move
// switches them).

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
  // Optional, one entry per row (empty: no such knowledge): the pixels of row
  // y outside [span_begin[y], span_end[y]) can only be background, i.e. their
  // data say D(0) = 0 and every other label kForbiddenCost. The solver then
  // fixes them without reading their data (the segmenter's ROI is about a
  // third such pixels); the result is the same.
  std::vector<int> span_begin, span_end;
  float Data(int p, int l) const { return data[static_cast<size_t>(p) * num_labels + l]; }
  double Evaluate(const std::vector<std::uint8_t>& labels) const;
};

struct GraphCutOptions {
  // Alpha-expansion sweeps over all labels, >= 1. segment (1 deg pose noise)
  // scored the same per phase with 1 as with 2 (harsh 0.830/0.804/0.851/0.833,
  // stage_lights 0.909/0.906/0.926) in half the cut's time.
  int max_cycles = 1;
  // Labels never expanded (e.g. materials without an appearance model); empty = none.
  std::vector<bool> skip_label;
  bool fix_dominated = true;  // the exact dominance reduction above (false: solve every pixel)
  // Multilevel banded cut (Lombaert et al., ICCV 2005), 0 = off (the exact
  // methods above only). Each level halves the grid into 2 x 2 blocks
  // (CoarsenGridEnergy), solved first; the fine grid then solves only the
  // band within band_px of the coarse labels' boundaries, starting from
  // them, every other pixel fixed at its block's label, and the expansion
  // of a label only over the band pixels within band_px + 1 of it. Not
  // exact: a structure narrower than a block can be lost.
  int coarse_levels = 0;
  int band_px = 2;  // half-width of the fine band around the coarse boundaries (px), >= 1
  bool Check() const;
};

struct GraphCutResult {
  std::vector<std::uint8_t> labels;  // y * width + x
  double energy = 0;
  int cycles = 0;
  int free_pixels = 0;  // pixels left to the cuts after the dominance reduction
  // With coarse_levels: the fine band's pixels (free_pixels counts them plus
  // the coarse levels' free blocks).
  int band_pixels = 0;
};

// The grid of 2 x 2 blocks of `energy` (the last column / row of an odd size
// holds 1 pixel per block): block data are the sums of their pixels' (at
// most kForbiddenCost); a boundary between blocks pays, per fine row or
// column it crosses, the cheapest fine edge within a pixel of it (where the
// fine cut can run); spans are the blocks that hold a span pixel. A
// labelling constant on the blocks costs at most its fine energy there
// (exactly that where the fine weights are uniform).
GridEnergy CoarsenGridEnergy(const GridEnergy& energy);

// The dominance reduction alone: per pixel the label it is fixed at, or
// kFreePixel. Some optimal labelling of E agrees with every fixed pixel.
inline constexpr std::uint8_t kFreePixel = 255;
std::vector<std::uint8_t> DominatedPixels(const GridEnergy& energy);

GraphCutResult MinimizeGridEnergy(const GridEnergy& energy, const GraphCutOptions& options = {});

}  // namespace stagecap
