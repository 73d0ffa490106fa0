#include "segmentation/graph_cut.h"

#include <algorithm>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/options.h"
#include "segmentation/max_flow.h"

namespace stagecap {

bool GraphCutOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(max_cycles, 1);
  STAGECAP_CHECK_OPTION_GE(coarse_levels, 0);
  STAGECAP_CHECK_OPTION_GE(band_px, 1);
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

// Row y's pixels that may take a label other than 0: [begin, end) of
// GridEnergy's spans, the whole row without them.
struct RowSpan {
  int begin, end;
};
RowSpan SpanOf(const GridEnergy& E, int y) {
  if (E.span_begin.empty()) return {0, E.width};
  return {E.span_begin[y], E.span_end[y]};
}

// The grid's edge weights in a layout indexed by pixel: right[p] between p
// and p + 1 (0 at the end of a row), down[p] between p and p + W (0 on the
// last row). A pixel's neighbours then need no division: the left one is
// p - 1 with right[p - 1], 0 when p starts a row (a zero weight adds
// nothing to the energy, so such a pair is skipped).
struct PaddedWeights {
  int width = 0, size = 0;
  std::vector<float> right, down;
  explicit PaddedWeights(const GridEnergy& E) : width(E.width), size(E.width * E.height) {
    const int W = E.width, H = E.height;
    right.assign(size, 0.0f);
    down.assign(size, 0.0f);
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x + 1 < W; ++x) right[y * W + x] = E.horizontal[y * (W - 1) + x];
    }
    std::copy(E.vertical.begin(), E.vertical.end(), down.begin());
    total.assign(size, 0.0f);
    for (int y = 0; y < H; ++y) {
      const RowSpan r = SpanOf(E, y);
      for (int p = y * W + r.begin; p < y * W + r.end; ++p) {
        float t = 0;  // summed in ForEachNeighbour's order
        ForEachNeighbour(p, [&](int, float w) { t += w; });
        total[p] = t;
      }
    }
  }
  // The sum of p's edge weights (0 outside the spans: never asked there).
  std::vector<float> total;
  // f(q, w) for the neighbours q of p joined by a positive weight w.
  template <typename F>
  void ForEachNeighbour(int p, F&& f) const {
    if (p > 0 && right[p - 1] > 0) f(p - 1, right[p - 1]);
    if (right[p] > 0) f(p + 1, right[p]);
    if (p >= width && down[p - width] > 0) f(p - width, down[p - width]);
    if (down[p] > 0) f(p + width, down[p]);
  }
};

// One expansion move of `alpha` over the free pixels `band` (or, with two
// labels, the exact binary cut over them). Updates `labels` in place (the
// move is the cheapest of all expansions of alpha, keeping every label
// among them, so the energy never rises) and returns how many pixels changed.
// band: the free pixels where alpha is allowed (binary: all free pixels).
int Expand(const GridEnergy& E, const PaddedWeights& pw, int alpha, bool binary,
           const std::vector<int>& band, std::vector<int>* node_of,
           std::vector<std::uint8_t>* labels) {
  std::vector<int>& node = *node_of;  // -1 outside the move
  thread_local std::vector<int> members;
  thread_local std::vector<float> cost_source, cost_sink;
  thread_local BoundedDegreeMaxFlow g;
  members.clear();
  for (int p : band) {
    // In the move: may switch to alpha. Out: already alpha, alpha forbidden
    // here, or alpha dearer than keeping by more than all of p's edge
    // weights: dropping such a p from any switch set lowers the energy
    // (its data term falls by more than its edges can rise), so no optimal
    // move switches it and it is a constant of the move (exact).
    if (binary) {
      node[p] = static_cast<int>(members.size());
      members.push_back(p);
      continue;
    }
    const int lp = (*labels)[p];
    if (lp == alpha) continue;
    if (E.Data(p, alpha) - E.Data(p, lp) > pw.total[p]) continue;
    node[p] = static_cast<int>(members.size());
    members.push_back(p);
  }
  const int active = static_cast<int>(members.size());
  if (active == 0) return 0;
  g.Reset(active);
  // Unary: x = 0 (source) keeps l_p (binary: label 1 - alpha), x = 1 (sink) takes alpha.
  cost_source.resize(active);
  cost_sink.resize(active);
  for (int i = 0; i < active; ++i) {
    const int p = members[i];
    const int keep = binary ? 1 - alpha : (*labels)[p];
    cost_source[i] = E.Data(p, keep);
    cost_sink[i] = E.Data(p, alpha);
  }
  int edges = 0;
  for (int i = 0; i < active; ++i) {
    const int p = members[i];
    const int lp = binary ? 1 - alpha : (*labels)[p];
    pw.ForEachNeighbour(p, [&](int q, float w) {
      const int j = node[q];
      if (j < 0) {  // q keeps its label (fixed, alpha, or alpha forbidden): unary on p
        const int lq = (*labels)[q];
        if (lq != lp) cost_source[i] += w;   // keeping its label next to q
        if (lq != alpha) cost_sink[i] += w;  // switching to alpha next to q
        return;
      }
      if (q < p) return;  // each pair of members once
      const int lq = binary ? 1 - alpha : (*labels)[q];
      const float A = lp != lq ? w : 0.f, B = w, C = w, D = 0.f;  // V(0,0), V(0,1), V(1,0), V(1,1)
      // E = A + (C - A) x_p + (D - C) x_q + (B + C - A - D)(1 - x_p) x_q
      cost_sink[i] += C - A;  // >= 0
      // (D - C) x_q = -w x_q: move to the source side of q: -w x_q = -w + w (1 - x_q)
      cost_source[j] += C - D;
      const float cap = B + C - A - D;  // >= 0 for Potts
      if (cap > 0) {
        g.AddEdge(i, j, cap, 0.f);  // cut when p in S (x_p = 0) and q in T (x_q = 1)
        ++edges;
      }
    });
  }
  for (int i = 0; i < active; ++i) {
    // The source -> i link is cut when i ends on the sink side (x_i = 1), so
    // it carries the cost of x_i = 1; i -> sink the cost of x_i = 0.
    const float m = std::min(cost_source[i], cost_sink[i]);
    g.AddTerminals(i, cost_sink[i] - m, cost_source[i] - m);
  }
  g.Solve();
  int changed = 0;
  for (int i = 0; i < active; ++i) {
    const int p = members[i];
    const bool to_alpha = !g.InSourceSet(i);
    const std::uint8_t before = (*labels)[p];
    if (to_alpha) {
      (*labels)[p] = static_cast<std::uint8_t>(alpha);
    } else if (binary) {
      (*labels)[p] = static_cast<std::uint8_t>(1 - alpha);
    }
    changed += (*labels)[p] != before;
    node[p] = -1;
  }
  return changed;
}

// Alpha-expansion sweeps over every label not skipped, label l moving only
// the pixels allowed[l], until a sweep changes nothing or max_cycles;
// returns the sweeps run.
int ExpansionSweeps(const GridEnergy& E, const PaddedWeights& pw, const GraphCutOptions& o,
                    const std::vector<std::vector<int>>& allowed, std::vector<int>* node,
                    std::vector<std::uint8_t>* labels) {
  int cycles = 0;
  while (cycles < o.max_cycles) {
    ++cycles;
    bool improved = false;
    for (int alpha = 0; alpha < E.num_labels; ++alpha) {
      if (alpha < static_cast<int>(o.skip_label.size()) && o.skip_label[alpha]) continue;
      improved |= Expand(E, pw, alpha, false, allowed[alpha], node, labels) > 0;
    }
    if (!improved) break;
  }
  return cycles;
}

// Per pixel its cheapest label (the lowest on ties).
std::vector<std::uint8_t> CheapestLabels(const GridEnergy& E) {
  const int N = E.width * E.height, L = E.num_labels;
  std::vector<std::uint8_t> best(N, 0);  // outside the spans: 0
  for (int y = 0; y < E.height; ++y) {
    const RowSpan r = SpanOf(E, y);
    for (int p = y * E.width + r.begin; p < y * E.width + r.end; ++p) {
      const float* d = &E.data[static_cast<size_t>(p) * L];
      int b = 0;
      for (int l = 1; l < L; ++l) {
        if (d[l] < d[b]) b = l;
      }
      best[p] = static_cast<std::uint8_t>(b);
    }
  }
  return best;
}

// E.Evaluate(labels) for labels that are 0 outside the spans (their data
// and their edges to each other add nothing): the same sums in the same
// order, over the spans and their borders only.
double SpanEnergy(const GridEnergy& E, const std::vector<std::uint8_t>& l) {
  if (E.span_begin.empty()) return E.Evaluate(l);
  const int W = E.width, H = E.height;
  double e = 0;
  for (int y = 0; y < H; ++y) {
    const RowSpan r = SpanOf(E, y);
    for (int p = y * W + r.begin; p < y * W + r.end; ++p) e += E.Data(p, l[p]);
  }
  for (int y = 0; y < H; ++y) {
    const RowSpan r = SpanOf(E, y);
    if (r.begin >= r.end) continue;
    for (int x = std::max(0, r.begin - 1); x < std::min(r.end, W - 1); ++x) {
      const int p = y * W + x;
      if (l[p] != l[p + 1]) e += E.horizontal[y * (W - 1) + x];
    }
  }
  for (int y = 0; y + 1 < H; ++y) {
    const RowSpan a = SpanOf(E, y), b = SpanOf(E, y + 1);
    int x0 = W, x1 = 0;  // the union of the two rows' spans
    for (const RowSpan& r : {a, b}) {
      if (r.begin >= r.end) continue;
      x0 = std::min(x0, r.begin);
      x1 = std::max(x1, r.end);
    }
    for (int x = x0; x < x1; ++x) {
      const int p = y * W + x;
      if (l[p] != l[p + W]) e += E.vertical[p];
    }
  }
  return e;
}

// best: CheapestLabels(E).
std::vector<std::uint8_t> Dominated(const GridEnergy& E, const PaddedWeights& pw,
                                    const std::vector<std::uint8_t>& best);

}  // namespace

std::vector<std::uint8_t> DominatedPixels(const GridEnergy& E) {
  return Dominated(E, PaddedWeights(E), CheapestLabels(E));
}

namespace {

std::vector<std::uint8_t> Dominated(const GridEnergy& E, const PaddedWeights& pw,
                                    const std::vector<std::uint8_t>& best) {
  // Pixel p can be fixed at its cheapest label a when, for every other l,
  //   D_p(l) - D_p(a) >= sum_{q free or fixed at l} w_pq - sum_{q fixed at a} w_pq
  // (switching p from l to a changes the edge to q by +w at most when q is
  // free, exactly +w when q is fixed at l, -w when fixed at a, 0 when fixed
  // at a third label): the switch then never raises the energy whatever the
  // free pixels do, so some optimal labelling has l_p = a, and fixing pixels
  // one after another keeps that true (each step is justified given the
  // earlier ones). Fixing a pixel only lowers its neighbours' requirements,
  // so they are examined again; the result does not depend on the order.
  // The largest requirement is all of p's weight (every neighbour free), so
  // a pixel whose margin covers that is fixed at once, without the queue
  // (most of the ROI: the pixels only the background may take).
  const int N = E.width * E.height, L = E.num_labels;
  std::vector<std::uint8_t> out(N, kFreePixel), queued(N, 0);
  std::vector<int> work;
  work.reserve(N);
  for (int y = E.height - 1; y >= 0; --y) {
    const RowSpan span = SpanOf(E, y);
    for (int x = E.width - 1; x >= 0; --x) {
      const int p = y * E.width + x;
      if (x < span.begin || x >= span.end) {  // background only: fixed (the rest is forbidden)
        out[p] = 0;
        continue;
      }
      const float* d = &E.data[static_cast<size_t>(p) * L];
      const int b = best[p];
      float margin = std::numeric_limits<float>::infinity();
      for (int l = 0; l < L; ++l) {
        if (l != b) margin = std::min(margin, d[l] - d[b]);
      }
      if (margin >= pw.total[p]) {
        out[p] = static_cast<std::uint8_t>(b);
      } else {
        work.push_back(p);  // examined from p = 0 up
        queued[p] = 1;
      }
    }
  }
  std::vector<float> at_label(L);
  while (!work.empty()) {
    const int p = work.back();
    work.pop_back();
    queued[p] = 0;
    if (out[p] != kFreePixel) continue;
    const int a = best[p];
    float free_w = 0;
    std::fill(at_label.begin(), at_label.end(), 0.0f);
    pw.ForEachNeighbour(p, [&](int q, float w) {
      const int fq = out[q];
      if (fq == kFreePixel) {
        free_w += w;
      } else {
        at_label[fq] += w;
      }
    });
    const float da = E.Data(p, a);
    bool dominated = true;
    for (int l = 0; l < L && dominated; ++l) {
      if (l != a) dominated = E.Data(p, l) - da >= free_w + at_label[l] - at_label[a];
    }
    if (!dominated) continue;
    out[p] = static_cast<std::uint8_t>(a);
    pw.ForEachNeighbour(p, [&](int q, float) {
      if (out[q] == kFreePixel && !queued[q]) {
        queued[q] = 1;
        work.push_back(q);
      }
    });
  }
  return out;
}

}  // namespace

GridEnergy CoarsenGridEnergy(const GridEnergy& E) {
  const int W = E.width, H = E.height, L = E.num_labels;
  GridEnergy C;
  C.width = (W + 1) / 2;
  C.height = (H + 1) / 2;
  C.num_labels = L;
  const int CW = C.width, CH = C.height;
  C.data.assign(static_cast<size_t>(CW) * CH * L, 0.0f);
  const bool spans = !E.span_begin.empty();
  // Blocks holding a pixel outside the spans: only the background there.
  std::vector<std::uint8_t> outside(spans ? static_cast<size_t>(CW) * CH : 0, 0);
  for (int y = 0; y < H; ++y) {
    const RowSpan r = SpanOf(E, y);
    float* row = &C.data[static_cast<size_t>(y / 2) * CW * L];
    for (int x = r.begin; x < r.end; ++x) {
      const float* d = &E.data[(static_cast<size_t>(y) * W + x) * L];
      float* c = row + static_cast<size_t>(x / 2) * L;
      for (int l = 0; l < L; ++l) c[l] += d[l];
    }
    if (!spans) continue;
    // Pixels outside [begin, end) touch the blocks outside [begin / 2, (end + 1) / 2)
    // and, when begin / end is odd, the block they share with a span pixel.
    const int b = r.begin < r.end ? r.begin : W, e = r.begin < r.end ? r.end : W;
    std::uint8_t* o = &outside[static_cast<size_t>(y / 2) * CW];
    for (int X = 0; X < (b + 1) / 2; ++X) o[X] = 1;
    for (int X = e / 2; X < CW; ++X) o[X] = 1;
  }
  for (size_t i = 0; i < outside.size(); ++i) {
    if (!outside[i]) continue;
    for (int l = 1; l < L; ++l) C.data[i * L + l] = kForbiddenCost;
  }
  for (float& d : C.data) d = std::min(d, kForbiddenCost);
  C.horizontal.assign(static_cast<size_t>(CH) * std::max(0, CW - 1), 0.0f);
  C.vertical.assign(static_cast<size_t>(std::max(0, CH - 1)) * CW, 0.0f);
  // The weight a coarse boundary pays per fine row (column): the cheapest
  // fine edge within a pixel of it, (2X, 2X + 1) to (2X + 2, 2X + 3). The
  // exact sum would charge the block boundary's own edges, but an image edge
  // that falls inside a block is where the fine cut will run (the band finds
  // it), and charging the smooth-region weights beside it (lambda each) made
  // the coarse cut drop thin parts whose edges miss the block grid.
  for (int y = 0; y < H && CW > 1; ++y) {
    const float* h = &E.horizontal[static_cast<size_t>(y) * (W - 1)];
    for (int X = 0; X + 1 < CW; ++X) {
      const int x = 2 * X + 1;  // the edge (x, x + 1) between the blocks
      float w = h[x];
      if (x - 1 >= 0) w = std::min(w, h[x - 1]);
      if (x + 1 < W - 1) w = std::min(w, h[x + 1]);
      C.horizontal[(y / 2) * (CW - 1) + X] += w;
    }
  }
  for (int Y = 0; Y + 1 < CH; ++Y) {
    const int y = 2 * Y + 1;  // the edges (x, y) - (x, y + 1) between the block rows
    for (int x = 0; x < W; ++x) {
      float w = E.vertical[static_cast<size_t>(y) * W + x];
      if (y - 1 >= 0) w = std::min(w, E.vertical[static_cast<size_t>(y - 1) * W + x]);
      if (y + 1 < H - 1) w = std::min(w, E.vertical[static_cast<size_t>(y + 1) * W + x]);
      C.vertical[Y * CW + x / 2] += w;
    }
  }
  if (spans) {
    C.span_begin.assign(CH, 0);
    C.span_end.assign(CH, 0);
    for (int Y = 0; Y < CH; ++Y) {
      int b = CW, e = 0;
      for (int y = 2 * Y; y < std::min(H, 2 * Y + 2); ++y) {
        const RowSpan r = SpanOf(E, y);
        if (r.begin >= r.end) continue;
        b = std::min(b, r.begin / 2);
        e = std::max(e, (r.end + 1) / 2);
      }
      if (b < e) {
        C.span_begin[Y] = b;
        C.span_end[Y] = e;
      }
    }
  }
  return C;
}

namespace {

// The band of CoarseToFine: the span pixels whose window of radius `rad`
// (a (2 rad + 1)^2 square) holds more than one label of `labels`, and per
// label l the band pixels whose window holds l and where l is allowed. The
// window's labels are the bits of Mask (label l: bit l mod the bits; with
// more labels than bits every label may expand over the whole band): bytes
// for up to 8 labels, so a vector register ORs 16 or 32 pixels at a time.
template <typename Mask>
void CollectBand(const GridEnergy& E, const std::vector<std::uint8_t>& labels, int rad,
                 std::vector<int>* band, std::vector<std::vector<int>>* allowed) {
  const int W = E.width, H = E.height, N = W * H, L = E.num_labels;
  constexpr int kBits = 8 * sizeof(Mask);
  const bool label_sets = L <= kBits;
  thread_local std::vector<Mask> bits, rows;  // kept between calls: no allocation once grown
  bits.resize(N);
  rows.assign(N, 0);
  for (int p = 0; p < N; ++p) bits[p] = static_cast<Mask>(Mask{1} << (labels[p] % kBits));
  for (int y = 0; y < H; ++y) {  // OR over each row's window
    const Mask* b = &bits[static_cast<size_t>(y) * W];
    Mask* t = &rows[static_cast<size_t>(y) * W];
    for (int k = -rad; k <= rad; ++k) {
      const int x0 = std::max(0, -k), x1 = std::min(W, W - k);
      for (int x = x0; x < x1; ++x) t[x] |= b[x + k];
    }
  }
  // Then over each column's, only where the band can be (the spans).
  for (int y = 0; y < H; ++y) {
    const RowSpan span = SpanOf(E, y);
    if (span.begin >= span.end) continue;
    Mask* b = &bits[static_cast<size_t>(y) * W];
    std::fill(b + span.begin, b + span.end, Mask{0});
    for (int yy = std::max(0, y - rad); yy <= std::min(H - 1, y + rad); ++yy) {
      const Mask* t = &rows[static_cast<size_t>(yy) * W];
      for (int x = span.begin; x < span.end; ++x) b[x] |= t[x];
    }
  }
  for (int y = 0; y < H; ++y) {
    const RowSpan span = SpanOf(E, y);
    for (int x = span.begin; x < span.end; ++x) {
      const int p = y * W + x;
      const unsigned m = bits[p];
      if ((m & (m - 1)) == 0) continue;  // one label in the window
      band->push_back(p);
      const float* d = &E.data[static_cast<size_t>(p) * L];
      for (int l = 0; l < L; ++l) {
        if ((!label_sets || (m >> l) & 1u) && d[l] < kForbiddenCost) (*allowed)[l].push_back(p);
      }
    }
  }
}

// One level of the multilevel banded cut (GraphCutOptions::coarse_levels).
GraphCutResult CoarseToFine(const GridEnergy& E, const GraphCutOptions& o) {
  const int W = E.width, H = E.height, N = W * H, L = E.num_labels;
  GraphCutOptions coarse_options = o;
  coarse_options.coarse_levels = o.coarse_levels - 1;
  const GraphCutResult coarse = MinimizeGridEnergy(CoarsenGridEnergy(E), coarse_options);
  const int CW = (W + 1) / 2;
  GraphCutResult r;
  r.labels.resize(N);
  for (int y = 0; y < H; ++y) {
    const std::uint8_t* c = &coarse.labels[static_cast<size_t>(y / 2) * CW];
    std::uint8_t* f = &r.labels[static_cast<size_t>(y) * W];
    for (int x = 0; x < W; ++x) f[x] = c[x / 2];
  }
  // The band: the pixels whose window of radius band_px + 1 holds more than
  // one coarse label (within band_px of a pixel pair across a coarse
  // boundary), inside the spans. The expansion of alpha takes only the band
  // pixels whose window holds alpha: labels move by a few pixels from the
  // coarse solution, not across a region of a third label.
  const int rad = o.band_px + 1;
  std::vector<int> band;
  std::vector<std::vector<int>> allowed(L);
  if (L <= 8) {
    CollectBand<std::uint8_t>(E, r.labels, rad, &band, &allowed);
  } else {
    CollectBand<std::uint32_t>(E, r.labels, rad, &band, &allowed);
  }
  r.band_pixels = static_cast<int>(band.size());
  r.free_pixels = r.band_pixels + coarse.free_pixels;
  if (!band.empty()) {
    const PaddedWeights pw(E);
    std::vector<int> node(N, -1);
    if (L == 2) {
      Expand(E, pw, 1, /*binary=*/true, band, &node, &r.labels);
      r.cycles = 1;
    } else {
      r.cycles = ExpansionSweeps(E, pw, o, allowed, &node, &r.labels);
    }
  }
  r.energy = SpanEnergy(E, r.labels);
  return r;
}

}  // namespace

GraphCutResult MinimizeGridEnergy(const GridEnergy& E, const GraphCutOptions& o) {
  ThrowIfInvalid(o, "GraphCutOptions");
  STAGECAP_CHECK(E.num_labels >= 1 && E.num_labels <= 255);
  STAGECAP_CHECK(static_cast<int>(E.data.size()) == E.width * E.height * E.num_labels);
  STAGECAP_CHECK(E.span_begin.size() == E.span_end.size() &&
                 (E.span_begin.empty() || static_cast<int>(E.span_begin.size()) == E.height));
  // Below 8 x 8 pixels a coarse level would hold too few blocks to say anything.
  if (o.coarse_levels > 0 && E.num_labels > 1 && E.width >= 8 && E.height >= 8)
    return CoarseToFine(E, o);
  GraphCutResult r;
  const int N = E.width * E.height;
  r.labels = CheapestLabels(E);
  if (E.num_labels == 1) {
    r.energy = E.Evaluate(r.labels);
    return r;
  }
  const PaddedWeights pw(E);
  std::vector<std::uint8_t> fixed(N, 0);
  if (o.fix_dominated) {
    const std::vector<std::uint8_t> dominated = Dominated(E, pw, r.labels);
    for (int p = 0; p < N; ++p) fixed[p] = dominated[p] != kFreePixel;
  }
  std::vector<int> band;
  for (int p = 0; p < N; ++p) {
    if (!fixed[p]) band.push_back(p);
  }
  r.free_pixels = static_cast<int>(band.size());
  std::vector<int> node(N, -1);
  if (E.num_labels == 2) {
    Expand(E, pw, 1, /*binary=*/true, band, &node, &r.labels);
    r.energy = SpanEnergy(E, r.labels);
    r.cycles = 1;
    return r;
  }
  // Per label the free pixels where it is allowed (its expansions touch no other).
  std::vector<std::vector<int>> allowed(E.num_labels);
  for (int p : band) {
    const float* d = &E.data[static_cast<size_t>(p) * E.num_labels];
    for (int l = 0; l < E.num_labels; ++l) {
      if (d[l] < kForbiddenCost) allowed[l].push_back(p);
    }
  }
  r.cycles = band.empty() ? 0 : ExpansionSweeps(E, pw, o, allowed, &node, &r.labels);
  r.energy = SpanEnergy(E, r.labels);
  return r;
}

}  // namespace stagecap
