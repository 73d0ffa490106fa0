#pragma once
// Max-flow / min-cut on graphs whose nodes have at most kMaxDegree
// neighbours (the 4-connected grids of the graph cuts): Boykov and
// Kolmogorov's augmenting-path algorithm (search trees grown from both
// terminals and reused after each augmentation; PAMI 2004), written for
// this fixed degree. Each node's arcs sit in kMaxDegree slots of flat arrays
// (no edge lists to chase), and Reset keeps every buffer, so the 7
// expansions of a frame and the frames of a view allocate nothing once
// warm. Capacities are float, >= 0.
//
// Usage: Reset(n); AddTerminals / AddEdge; Solve(); InSourceSet(i).

#include <cstddef>
#include <cstdint>
#include <vector>

namespace stagecap {

class BoundedDegreeMaxFlow {
 public:
  static constexpr int kMaxDegree = 4;

  // n nodes 0..n-1, no edges, no terminal capacity.
  void Reset(int num_nodes);
  // Adds capacity from the source to i and from i to the sink (both >= 0).
  void AddTerminals(int i, float source_cap, float sink_cap);
  // The arc pair i -> j (capacity cap_ij) and j -> i (cap_ji); i != j, each
  // node in at most kMaxDegree pairs (checked).
  void AddEdge(int i, int j, float cap_ij, float cap_ji);
  // The maximum flow (= the capacity of the minimum cut).
  double Solve();
  // After Solve: whether i is on the source side of a minimum cut (nodes
  // the residual graph connects to neither terminal count as source side).
  bool InSourceSet(int i) const { return tree_[i] != kSink; }
  int num_nodes() const { return static_cast<int>(tree_.size()); }

 private:
  static constexpr std::uint8_t kFree = 0, kSource = 1, kSink = 2;
  static constexpr int kTerminal = -1, kOrphan = -2, kNone = -3;
  // Residual capacity of the arc that carries flow into i's tree position:
  // S-tree: parent -> i; T-tree: i -> parent.
  float TreeArcCapacity(int i) const;
  void Augment(int s_node, int t_node, int arc_s_to_t);
  void Adopt();
  void MakeActive(int i);

  std::vector<int> degree_;
  std::vector<int> arc_to_;      // node * kMaxDegree + k
  std::vector<int> arc_rev_;     // index of the reverse arc
  std::vector<float> arc_cap_;   // residual capacity
  std::vector<float> terminal_;  // > 0: residual from the source; < 0: to the sink
  std::vector<std::uint8_t> tree_;
  std::vector<int> parent_;  // arc from the node to its parent, or kTerminal/kOrphan/kNone
  std::vector<int> ts_, dist_;
  std::vector<std::uint8_t> active_flag_;
  std::vector<int> active_;  // FIFO of active nodes (lazy: stale entries skipped)
  std::vector<int> orphans_;
  size_t active_head_ = 0;
  int time_ = 0;
  double flow_ = 0;
};

}  // namespace stagecap
