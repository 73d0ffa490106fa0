#include "segmentation/max_flow.h"

#include <algorithm>
#include <limits>

#include "core/check.h"

namespace stagecap {

void BoundedDegreeMaxFlow::Reset(int n) {
  STAGECAP_CHECK(n >= 0);
  degree_.assign(n, 0);
  arc_to_.resize(static_cast<size_t>(n) * kMaxDegree);
  arc_rev_.resize(static_cast<size_t>(n) * kMaxDegree);
  arc_cap_.resize(static_cast<size_t>(n) * kMaxDegree);
  terminal_.assign(n, 0.0f);
  // Solve sets every node's tree, parent, time stamp, distance and active
  // flag before it reads them: sized here, not filled twice. tree_ is filled
  // so that InSourceSet before any Solve says source side.
  tree_.assign(n, kFree);
  parent_.resize(n);
  ts_.resize(n);
  dist_.resize(n);
  active_flag_.resize(n);
  active_.clear();
  orphans_.clear();
  active_head_ = 0;
  time_ = 0;
  flow_ = 0;
}

void BoundedDegreeMaxFlow::AddTerminals(int i, float source_cap, float sink_cap) {
  STAGECAP_CHECK(i >= 0 && i < num_nodes() && source_cap >= 0 && sink_cap >= 0);
  // The node keeps the net of its terminal capacities; the common part
  // min(source, sink) is flow already (every cut pays it).
  const float r = terminal_[i];
  if (r > 0) {
    source_cap += r;
  } else {
    sink_cap -= r;
  }
  flow_ += std::min(source_cap, sink_cap);
  terminal_[i] = source_cap - sink_cap;
}

void BoundedDegreeMaxFlow::AddEdge(int i, int j, float cap_ij, float cap_ji) {
  STAGECAP_CHECK(i >= 0 && i < num_nodes() && j >= 0 && j < num_nodes() && i != j);
  STAGECAP_CHECK(cap_ij >= 0 && cap_ji >= 0);
  STAGECAP_CHECK(degree_[i] < kMaxDegree && degree_[j] < kMaxDegree);
  const int a = i * kMaxDegree + degree_[i]++, b = j * kMaxDegree + degree_[j]++;
  arc_to_[a] = j;
  arc_rev_[a] = b;
  arc_cap_[a] = cap_ij;
  arc_to_[b] = i;
  arc_rev_[b] = a;
  arc_cap_[b] = cap_ji;
}

void BoundedDegreeMaxFlow::MakeActive(int i) {
  if (active_flag_[i]) return;
  active_flag_[i] = 1;
  active_.push_back(i);
}

float BoundedDegreeMaxFlow::TreeArcCapacity(int i) const {
  const int a = parent_[i];
  return tree_[i] == kSource ? arc_cap_[arc_rev_[a]] : arc_cap_[a];
}

void BoundedDegreeMaxFlow::Augment(int s_node, int t_node, int c) {
  // Bottleneck of source -> ... -> s_node -> t_node -> ... -> sink.
  float f = arc_cap_[c];
  for (int i = s_node;;) {
    const int a = parent_[i];
    if (a == kTerminal) {
      f = std::min(f, terminal_[i]);
      break;
    }
    f = std::min(f, arc_cap_[arc_rev_[a]]);
    i = arc_to_[a];
  }
  for (int i = t_node;;) {
    const int a = parent_[i];
    if (a == kTerminal) {
      f = std::min(f, -terminal_[i]);
      break;
    }
    f = std::min(f, arc_cap_[a]);
    i = arc_to_[a];
  }
  // Push f; arcs (and terminal links) left without residual capacity cut
  // their node from its tree: it becomes an orphan. The bottleneck's own
  // value minus f is exactly 0 in floating point.
  arc_cap_[c] -= f;
  arc_cap_[arc_rev_[c]] += f;
  for (int i = s_node;;) {
    const int a = parent_[i];
    if (a == kTerminal) {
      terminal_[i] -= f;
      if (terminal_[i] <= 0) {
        terminal_[i] = 0;
        parent_[i] = kOrphan;
        orphans_.push_back(i);
      }
      break;
    }
    const int r = arc_rev_[a], next = arc_to_[a];
    arc_cap_[r] -= f;
    arc_cap_[a] += f;
    if (arc_cap_[r] <= 0) {
      arc_cap_[r] = 0;
      parent_[i] = kOrphan;
      orphans_.push_back(i);
    }
    i = next;
  }
  for (int i = t_node;;) {
    const int a = parent_[i];
    if (a == kTerminal) {
      terminal_[i] += f;
      if (terminal_[i] >= 0) {
        terminal_[i] = 0;
        parent_[i] = kOrphan;
        orphans_.push_back(i);
      }
      break;
    }
    const int next = arc_to_[a];
    arc_cap_[a] -= f;
    arc_cap_[arc_rev_[a]] += f;
    if (arc_cap_[a] <= 0) {
      arc_cap_[a] = 0;
      parent_[i] = kOrphan;
      orphans_.push_back(i);
    }
    i = next;
  }
  flow_ += f;
}

void BoundedDegreeMaxFlow::Adopt() {
  constexpr int kInfinite = std::numeric_limits<int>::max();
  for (size_t k = 0; k < orphans_.size(); ++k) {
    const int p = orphans_[k];
    const std::uint8_t t = tree_[p];
    const int base = p * kMaxDegree;
    // A new parent: a neighbour in the same tree with residual capacity
    // towards p's side whose own path reaches the terminal (not an orphan),
    // the closest to the terminal (distances cached per time stamp).
    int best_arc = kNone, best_dist = kInfinite;
    for (int a = base; a < base + degree_[p]; ++a) {
      const int q = arc_to_[a];
      if (tree_[q] != t) continue;
      const float cap = t == kSource ? arc_cap_[arc_rev_[a]] : arc_cap_[a];
      if (cap <= 0) continue;
      int d = 0, j = q;
      for (;;) {
        if (ts_[j] == time_) {
          d += dist_[j];
          break;
        }
        const int pa = parent_[j];
        ++d;
        if (pa == kTerminal) {
          ts_[j] = time_;
          dist_[j] = 1;
          break;
        }
        if (pa == kOrphan) {
          d = kInfinite;
          break;
        }
        j = arc_to_[pa];
      }
      if (d == kInfinite) continue;
      if (d < best_dist) {
        best_dist = d;
        best_arc = a;
      }
      for (j = q; ts_[j] != time_; j = arc_to_[parent_[j]]) {
        ts_[j] = time_;
        dist_[j] = d--;
      }
    }
    if (best_arc != kNone) {
      parent_[p] = best_arc;
      ts_[p] = time_;
      dist_[p] = best_dist + 1;
      continue;
    }
    // None: p leaves the tree. Its tree neighbours that could reach it grow
    // again, its children are orphans too; distances cached before that may
    // run through them, so the cache starts over (a new time stamp).
    ++time_;
    for (int a = base; a < base + degree_[p]; ++a) {
      const int q = arc_to_[a];
      if (tree_[q] != t) continue;
      const float cap = t == kSource ? arc_cap_[arc_rev_[a]] : arc_cap_[a];
      if (cap > 0) MakeActive(q);
      const int pa = parent_[q];
      if (pa >= 0 && arc_to_[pa] == p) {
        parent_[q] = kOrphan;
        orphans_.push_back(q);
      }
    }
    tree_[p] = kFree;
    parent_[p] = kNone;
  }
  orphans_.clear();
}

double BoundedDegreeMaxFlow::Solve() {
  const int n = num_nodes();
  active_.clear();
  active_head_ = 0;
  time_ = 0;
  for (int i = 0; i < n; ++i) {
    ts_[i] = 0;
    active_flag_[i] = 0;
    if (terminal_[i] > 0) {
      tree_[i] = kSource;
    } else if (terminal_[i] < 0) {
      tree_[i] = kSink;
    } else {
      tree_[i] = kFree;
      parent_[i] = kNone;
      continue;
    }
    parent_[i] = kTerminal;
    dist_[i] = 1;
    MakeActive(i);
  }
  while (active_head_ < active_.size()) {
    const int p = active_[active_head_];
    const std::uint8_t t = tree_[p];
    if (t == kFree) {
      active_flag_[p] = 0;
      ++active_head_;
      continue;
    }
    // Grow p's tree by one layer; stop at an arc to the other tree.
    int s_node = -1, t_node = -1, bridge = -1;
    const int base = p * kMaxDegree;
    for (int a = base; a < base + degree_[p]; ++a) {
      const int q = arc_to_[a];
      const int into_q = t == kSource ? a : arc_rev_[a];  // the arc flow would use
      if (arc_cap_[into_q] <= 0) continue;
      if (tree_[q] == kFree) {
        tree_[q] = t;
        parent_[q] = arc_rev_[a];  // q -> p
        ts_[q] = ts_[p];
        dist_[q] = dist_[p] + 1;
        MakeActive(q);
      } else if (tree_[q] != t) {
        s_node = t == kSource ? p : q;
        t_node = t == kSource ? q : p;
        bridge = into_q;
        break;
      } else if (ts_[q] <= ts_[p] && dist_[q] > dist_[p]) {
        // Same tree and p is nearer the terminal: shorter paths (BK's heuristic).
        parent_[q] = arc_rev_[a];
        ts_[q] = ts_[p];
        dist_[q] = dist_[p] + 1;
      }
    }
    if (bridge < 0) {  // p's layer is done
      active_flag_[p] = 0;
      ++active_head_;
      continue;
    }
    ++time_;
    Augment(s_node, t_node, bridge);
    Adopt();
    // p stays at the head: it may have more paths.
  }
  return flow_;
}

}  // namespace stagecap
