#include "segmentation/graph_cut.h"

#include <limits>

#include <opencv2/imgproc/detail/gcgraph.hpp>

#include "core/check.h"
#include "core/options.h"

namespace stagecap {

bool GraphCutOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(max_cycles, 1);
  return true;
}

double GridEnergy::Evaluate(const std::vector<std::uint8_t>& l) const {
  double e = 0;
  for (int p = 0; p < width * height; ++p) e += Data(p, l[p]);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x + 1 < width; ++x) {
      const int p = y * width + x;
      if (l[p] != l[p + 1]) e += horizontal[y * (width - 1) + x];
    }
  }
  for (int y = 0; y + 1 < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const int p = y * width + x;
      if (l[p] != l[p + width]) e += vertical[p];
    }
  }
  return e;
}

namespace {

// One expansion move of `alpha` (or, with two labels, the exact binary cut:
// then every pixel is free). Returns the new labels.
void Expand(const GridEnergy& E, int alpha, bool binary, std::vector<std::uint8_t>* labels) {
  const int W = E.width, H = E.height, N = W * H;
  std::vector<int> node(N, -1);
  int active = 0;
  for (int p = 0; p < N; ++p) {
    // Free: may switch to alpha. Fixed: already alpha, or alpha is forbidden here.
    if (binary || ((*labels)[p] != alpha && E.Data(p, alpha) < kForbiddenCost)) node[p] = active++;
  }
  if (active == 0) return;
  cv::detail::GCGraph<float> g(active, 2 * 2 * active);
  for (int i = 0; i < active; ++i) g.addVtx();
  // Unary: x = 0 (source) keeps l_p (binary: label 1 - alpha), x = 1 (sink) takes alpha.
  std::vector<float> cost_source(active), cost_sink(active);
  int edges = 0;
  for (int p = 0; p < N; ++p) {
    const int i = node[p];
    if (i < 0) continue;
    const int keep = binary ? 1 - alpha : (*labels)[p];
    cost_source[i] = E.Data(p, keep);
    cost_sink[i] = E.Data(p, alpha);
  }
  auto pair = [&](int p, int q, float w) {
    const int i = node[p], j = node[q];
    if (i < 0 && j < 0) return;
    if (i < 0 || j < 0) {  // one end is fixed (at alpha or at its own label): unary on the other
      const int k = i < 0 ? j : i;
      const int fixed = (*labels)[i < 0 ? p : q];
      const int keep = (*labels)[i < 0 ? q : p];
      if (fixed != keep) cost_source[k] += w;  // keeping its label next to the fixed one
      if (fixed != alpha) cost_sink[k] += w;   // switching to alpha next to the fixed one
      return;
    }
    const int lp = binary ? 1 - alpha : (*labels)[p], lq = binary ? 1 - alpha : (*labels)[q];
    const float A = lp != lq ? w : 0.f, B = w, C = w, D = 0.f;  // V(0,0), V(0,1), V(1,0), V(1,1)
    // E = A + (C - A) x_p + (D - C) x_q + (B + C - A - D)(1 - x_p) x_q
    cost_sink[i] += C - A;  // >= 0
    // (D - C) x_q = -w x_q: move to the source side of q: -w x_q = -w + w (1 - x_q)
    cost_source[j] += C - D;
    const float cap = B + C - A - D;  // >= 0 for Potts
    if (cap > 0) {
      g.addEdges(i, j, cap, 0.f);  // cut when p in S (x_p = 0) and q in T (x_q = 1)
      ++edges;
    }
  };
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const int p = y * W + x;
      if (x + 1 < W) pair(p, p + 1, E.horizontal[y * (W - 1) + x]);
      if (y + 1 < H) pair(p, p + W, E.vertical[p]);
    }
  }
  for (int i = 0; i < active; ++i) {
    // GCGraph: addTermWeights(i, source -> i, i -> sink); the s->i edge is cut
    // when i ends in the sink set, so it carries the cost of x_i = 1.
    const float m = std::min(cost_source[i], cost_sink[i]);
    g.addTermWeights(i, cost_sink[i] - m, cost_source[i] - m);
  }
  if (edges > 0) g.maxFlow();  // GCGraph asserts on a graph without edges
  for (int p = 0; p < N; ++p) {
    const int i = node[p];
    if (i < 0) continue;
    const bool to_alpha = edges > 0 ? !g.inSourceSegment(i) : cost_sink[i] < cost_source[i];
    if (to_alpha) {
      (*labels)[p] = static_cast<std::uint8_t>(alpha);
    } else if (binary) {
      (*labels)[p] = static_cast<std::uint8_t>(1 - alpha);
    }
  }
}

}  // namespace

GraphCutResult MinimizeGridEnergy(const GridEnergy& E, const GraphCutOptions& o) {
  ThrowIfInvalid(o, "GraphCutOptions");
  STAGECAP_CHECK(E.num_labels >= 1 && E.num_labels <= 255);
  STAGECAP_CHECK(static_cast<int>(E.data.size()) == E.width * E.height * E.num_labels);
  GraphCutResult r;
  const int N = E.width * E.height;
  r.labels.assign(N, 0);
  for (int p = 0; p < N; ++p) {
    int best = 0;
    for (int l = 1; l < E.num_labels; ++l) {
      if (E.Data(p, l) < E.Data(p, best)) best = l;
    }
    r.labels[p] = static_cast<std::uint8_t>(best);
  }
  if (E.num_labels == 1) return r;
  if (E.num_labels == 2) {
    Expand(E, 1, /*binary=*/true, &r.labels);
    r.energy = E.Evaluate(r.labels);
    r.cycles = 1;
    return r;
  }
  r.energy = E.Evaluate(r.labels);
  for (r.cycles = 0; r.cycles < o.max_cycles;) {
    ++r.cycles;
    bool improved = false;
    for (int alpha = 0; alpha < E.num_labels; ++alpha) {
      if (alpha < static_cast<int>(o.skip_label.size()) && o.skip_label[alpha]) continue;
      std::vector<std::uint8_t> trial = r.labels;
      Expand(E, alpha, false, &trial);
      const double e = E.Evaluate(trial);
      if (e < r.energy - 1e-6 * std::max(1.0, std::abs(r.energy))) {
        r.energy = e;
        r.labels = std::move(trial);
        improved = true;
      }
    }
    if (!improved) break;
  }
  return r;
}

}  // namespace stagecap
