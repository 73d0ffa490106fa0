#include "segmentation/max_flow.h"

#include <array>
#include <random>
#include <vector>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc/detail/gcgraph.hpp>

namespace stagecap {
namespace {

// A random W x H 4-connected graph: arc capacities and terminal capacities,
// some zero (sparse links make orphans and free nodes common).
struct RandomGrid {
  int W, H;
  std::vector<float> source, sink;         // per node
  std::vector<std::array<float, 4>> arcs;  // per pair (right, down): cap_ij, cap_ji
  std::vector<std::pair<int, int>> pairs;
  RandomGrid(int w, int h, std::uint64_t seed) : W(w), H(h) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 10.0f);
    std::bernoulli_distribution zero(0.3);
    const int n = W * H;
    for (int i = 0; i < n; ++i) {
      source.push_back(zero(rng) ? 0.0f : u(rng));
      sink.push_back(zero(rng) ? 0.0f : u(rng));
    }
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const int p = y * W + x;
        if (x + 1 < W) pairs.push_back({p, p + 1});
        if (y + 1 < H) pairs.push_back({p, p + W});
      }
    }
    for (size_t k = 0; k < pairs.size(); ++k)
      arcs.push_back({zero(rng) ? 0.0f : u(rng), zero(rng) ? 0.0f : u(rng), 0, 0});
  }
  // Capacity of the cut with `in_source` on the source side.
  double CutCapacity(const std::vector<bool>& in_source) const {
    double c = 0;
    for (size_t i = 0; i < source.size(); ++i) c += in_source[i] ? sink[i] : source[i];
    for (size_t k = 0; k < pairs.size(); ++k) {
      const auto [i, j] = pairs[k];
      if (in_source[i] && !in_source[j]) c += arcs[k][0];
      if (in_source[j] && !in_source[i]) c += arcs[k][1];
    }
    return c;
  }
  double Solve(BoundedDegreeMaxFlow* g, std::vector<bool>* in_source) const {
    g->Reset(static_cast<int>(source.size()));
    for (size_t i = 0; i < source.size(); ++i)
      g->AddTerminals(static_cast<int>(i), source[i], sink[i]);
    for (size_t k = 0; k < pairs.size(); ++k)
      g->AddEdge(pairs[k].first, pairs[k].second, arcs[k][0], arcs[k][1]);
    const double flow = g->Solve();
    in_source->assign(source.size(), false);
    for (size_t i = 0; i < source.size(); ++i)
      (*in_source)[i] = g->InSourceSet(static_cast<int>(i));
    return flow;
  }
  double ReferenceFlow() const {
    cv::detail::GCGraph<double> g(static_cast<int>(source.size()), 2 * pairs.size());
    for (size_t i = 0; i < source.size(); ++i) g.addVtx();
    for (size_t i = 0; i < source.size(); ++i)
      g.addTermWeights(static_cast<int>(i), source[i], sink[i]);
    for (size_t k = 0; k < pairs.size(); ++k)
      g.addEdges(pairs[k].first, pairs[k].second, arcs[k][0], arcs[k][1]);
    return g.maxFlow();
  }
};

TEST_CASE("max flow equals the brute-force minimum cut on small grids") {
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    const RandomGrid grid(4, 3, seed);  // 12 nodes: 4096 cuts
    BoundedDegreeMaxFlow g;
    std::vector<bool> cut;
    const double flow = grid.Solve(&g, &cut);
    double best = 1e30;
    const int n = grid.W * grid.H;
    for (int mask = 0; mask < (1 << n); ++mask) {
      std::vector<bool> s(n);
      for (int i = 0; i < n; ++i) s[i] = (mask >> i) & 1;
      best = std::min(best, grid.CutCapacity(s));
    }
    INFO("seed " << seed);
    CHECK(flow == Approx(best).epsilon(1e-5));
    CHECK(grid.CutCapacity(cut) == Approx(best).epsilon(1e-5));  // the cut it reports is minimal
  }
}

TEST_CASE("max flow agrees with OpenCV's GCGraph on larger grids, and buffers are reused") {
  BoundedDegreeMaxFlow g;  // one solver for every grid: Reset must clear all state
  for (std::uint64_t seed = 100; seed < 120; ++seed) {
    const RandomGrid grid(seed % 2 ? 57 : 23, seed % 3 ? 41 : 64, seed);
    std::vector<bool> cut;
    const double flow = grid.Solve(&g, &cut);
    const double reference = grid.ReferenceFlow();
    INFO("seed " << seed);
    CHECK(flow == Approx(reference).epsilon(1e-4));
    CHECK(grid.CutCapacity(cut) == Approx(reference).epsilon(1e-4));
  }
}

TEST_CASE(
    "max flow: terminal capacities added twice net out, a node without links is source side") {
  BoundedDegreeMaxFlow g;
  g.Reset(3);
  g.AddTerminals(0, 5, 2);  // net 3 from the source, 2 already flowing
  g.AddTerminals(0, 0, 4);  // net 1 to the sink, 3 more flowing
  g.AddTerminals(1, 0, 1);
  g.AddEdge(0, 1, 0.5f, 0);
  // Node 2 has nothing: either side is minimal, reported on the source side.
  CHECK(g.Solve() == Approx(5.0));  // 2 + 3 + 0 (node 0 is sink side: no more flow)
  CHECK(!g.InSourceSet(0));
  CHECK(!g.InSourceSet(1));
  CHECK(g.InSourceSet(2));
}

}  // namespace
}  // namespace stagecap
