// A batch of B trees searched together; see tree.h for what the trees hold.
#pragma once

#include <algorithm>
#include <vector>

#include "tree.h"

namespace zenzero {

class Batch {
 public:
  Batch(int batch, int width, Params params, bool stochastic)
      : params_(params), width_(width), stochastic_(stochastic), trees_(batch) {
    if (batch < 1) throw std::invalid_argument("batch must be >= 1");
    if (width < 1) throw std::invalid_argument("width must be >= 1");
    if (params.num_simulations < 1) throw std::invalid_argument("num_simulations must be >= 1");
    leaf_parent_.assign(batch, 0);
    leaf_parent_row_.assign(batch, 0);
    new_node_row_.assign(batch, 0);
    leaf_slot_.assign(batch, 0);
    new_node_.assign(batch, 0);
    needs_eval_.assign(batch, 0);
    parent_chance_.assign(batch, 0);
    depth_.assign(batch, 0);
    considered_.assign(batch, 0);
  }

  int batch() const { return int(trees_.size()); }
  int width() const { return width_; }
  const Params& params() const { return params_; }

  // Starts B new searches. logits/legal: [B, W]; values: [B]; to_play: [B] (-1: one player, else 0 or 1);
  // gumbel: [B, W] or null (Gumbel rule only).
  void reset(const float* logits, const float* values, const uint8_t* legal, const int8_t* to_play,
             const float* gumbel) {
    sim_ = 0;
    ready_ = true;
    traversed_ = false;
    int max_considered = 0;
    for (int b = 0; b < batch(); ++b) {
      Tree& t = trees_[b];
      t.clear(params_.num_simulations + 1, width_);
      t.two_player = to_play[b] >= 0;
      NewNode root;
      root.predicted = values[b];
      root.reset = true;
      root.player = t.two_player ? to_play[b] : 0;
      t.add_node(root, logits + size_t(b) * width_, legal + size_t(b) * width_, width_);
      t.gumbel.assign(width_, 0.0);
      int num_legal = 0;
      for (int a = 0; a < width_; ++a) {
        if (gumbel) t.gumbel[a] = gumbel[size_t(b) * width_ + a];
        num_legal += legal[size_t(b) * width_ + a] ? 1 : 0;
      }
      considered_[b] = std::min(params_.max_considered, num_legal);
      max_considered = std::max(max_considered, considered_[b]);
    }
    // pUCT's exploration factor by parent visit count, (log((N + c2 + 1) / c2) + c1) * sqrt(N), computed once
    pb_c_.resize(params_.num_simulations + 1);
    for (int n = 0; n <= params_.num_simulations; ++n) {
      double pb_c = std::log((double(n) + params_.pb_c_base + 1.0) / params_.pb_c_base) + params_.pb_c_init;
      pb_c_[n] = pb_c * std::sqrt(double(n));
    }
    schedules_.assign(max_considered + 1, {});
    for (int b = 0; b < batch(); ++b)
      if (schedules_[considered_[b]].empty())
        schedules_[considered_[b]] = considered_visits(considered_[b], params_.num_simulations);
  }

  // Walks every tree to its leaf; fills leaf_parent, leaf_slot, new_node, needs_eval, parent_chance, depth.
  void traverse() {
    if (!ready_ || sim_ >= params_.num_simulations)
      throw std::invalid_argument("traverse: no simulation left (call reset first)");
    if (traversed_) throw std::invalid_argument("traverse: call expand after each traverse");
    traversed_ = true;
    for (int b = 0; b < batch(); ++b) {
      Tree& t = trees_[b];
      t.path.assign(1, kRoot);
      t.revisit = kUnexpanded;
      int32_t node = kRoot;
      while (true) {
        int slot = select(t, b, node);
        if (slot < 0) {  // nothing to choose (no legal slot): back up this node's value again
          t.revisit = node;
          break;
        }
        int32_t c = t.child[size_t(t.first_slot[node]) + slot];
        if (c == kUnexpanded) {
          t.leaf_parent = node;
          t.leaf_slot = slot;
          break;
        }
        t.path.push_back(c);
        if (t.terminal[c]) {
          t.revisit = c;
          break;
        }
        node = c;
      }
      needs_eval_[b] = t.revisit == kUnexpanded;
      leaf_parent_[b] = t.revisit == kUnexpanded ? t.leaf_parent : t.revisit;
      leaf_slot_[b] = t.revisit == kUnexpanded ? t.leaf_slot : -1;
      new_node_[b] = int64_t(t.visits.size());
      parent_chance_[b] = t.chance[leaf_parent_[b]];
      depth_[b] = int32_t(t.path.size()) - (t.revisit == kUnexpanded ? 0 : 1);
      leaf_parent_row_[b] = leaf_parent_[b] * batch() + b;
      new_node_row_[b] = new_node_[b] * batch() + b;
    }
  }

  // Slots chosen from the root to the leaf of the last traversal, [B, max_depth], padded with -1.
  void path_slots(int64_t* out, int max_depth) const {
    if (!ready_) throw std::invalid_argument("path_slots: call reset first");
    for (int b = 0; b < batch(); ++b) {
      const Tree& t = trees_[b];
      int64_t* row = out + size_t(b) * max_depth;
      std::fill(row, row + max_depth, -1);
      int d = 0;
      for (size_t i = 1; i < t.path.size() && d < max_depth; ++i) row[d++] = slot_of(t, t.path[i]);
      if (t.revisit == kUnexpanded && d < max_depth) row[d++] = t.leaf_slot;
    }
  }

  // Adds the evaluated leaves and backs up every tree. Rows with needs_eval false ignore their inputs.
  // logits/legal: [B, W]; values, rewards (value prefixes if params.value_prefix): [B];
  // terminal, reset: [B] or null.
  void expand(const float* logits, const float* values, const float* rewards, const uint8_t* legal,
              const uint8_t* terminal, const uint8_t* reset) {
    if (!traversed_) throw std::invalid_argument("expand: call traverse first");
    traversed_ = false;
    std::vector<uint8_t> ones;
    if (!legal) ones.assign(width_, 1);
    for (int b = 0; b < batch(); ++b) {
      Tree& t = trees_[b];
      if (t.revisit != kUnexpanded) {
        t.backup(t.value(t.revisit), params_.discount);
        continue;
      }
      int32_t par = t.leaf_parent;
      NewNode leaf;
      leaf.parent = par;
      leaf.slot = t.leaf_slot;
      leaf.chance = stochastic_ && !t.chance[par];
      leaf.player = leaf.chance ? t.player[par] : (t.two_player ? 1 - t.player[par] : t.player[par]);
      leaf.predicted = values[b];
      leaf.reward = rewards[b];
      if (params_.value_prefix) {
        leaf.prefix = rewards[b];
        leaf.reward = t.reset[par] ? leaf.prefix : leaf.prefix - t.prefix[par];
      }
      leaf.terminal = terminal && terminal[b];
      leaf.reset = reset ? bool(reset[b]) : false;
      const uint8_t* mask = legal ? legal + size_t(b) * width_ : ones.data();
      int32_t n = t.add_node(leaf, logits + size_t(b) * width_, mask, width_);
      t.path.push_back(n);
      t.backup(leaf.predicted, params_.discount);
    }
    ++sim_;
  }

  // visits, q: [B, W]; root_values: [B]; policy: [B, W] (Gumbel: the improved policy, pUCT: visit shares);
  // action: [B] (Gumbel: the chosen action; pUCT: the most visited).
  void results(int64_t* visits, double* root_values, double* q, double* policy, int64_t* action) const {
    if (!ready_) throw std::invalid_argument("results: call reset first");
    for (int b = 0; b < batch(); ++b) {
      const Tree& t = trees_[b];
      size_t first = size_t(t.first_slot[kRoot]);
      int64_t* vrow = visits + size_t(b) * width_;
      double* qrow = q + size_t(b) * width_;
      double* prow = policy + size_t(b) * width_;
      int64_t total = 0, most = -1;
      int64_t best = 0;
      for (int a = 0; a < width_; ++a) {
        int32_t c = t.child[first + a];
        vrow[a] = c == kUnexpanded ? 0 : t.visits[c];
        qrow[a] = (c == kUnexpanded || t.visits[c] == 0) ? 0.0 : t.q(kRoot, c, params_.discount);
        total += vrow[a];
        if (t.legal[first + a] && vrow[a] > most) {
          most = vrow[a];
          best = a;
        }
      }
      root_values[b] = t.value(kRoot);
      if (params_.rule == Rule::kGumbel) {
        std::vector<double> sigma = completed_sigma(t, kRoot);
        softmax_shifted(t, kRoot, sigma, prow);
        double best_score = -kInf;
        for (int a = 0; a < width_; ++a) {
          if (!t.legal[first + a] || vrow[a] != most) continue;
          double s = t.gumbel[a] + t.logit[first + a] + sigma[a];
          if (s > best_score) {
            best_score = s;
            best = a;
          }
        }
      } else {
        for (int a = 0; a < width_; ++a) prow[a] = total > 0 ? double(vrow[a]) / double(total) : 0.0;
      }
      action[b] = best;
    }
  }

  std::vector<int64_t> leaf_parent_, leaf_slot_, new_node_;
  // the same nodes as rows of a node-major [(num_simulations + 1) * B] table (node * B + b)
  std::vector<int64_t> leaf_parent_row_, new_node_row_;
  std::vector<uint8_t> needs_eval_, parent_chance_;
  std::vector<int32_t> depth_;

 private:
  static int slot_of(const Tree& t, int32_t node) {
    int32_t p = t.parent[node];
    size_t first = size_t(t.first_slot[p]);
    for (int a = 0; a < t.num_slots[p]; ++a)
      if (t.child[first + a] == node) return a;
    return -1;
  }

  int select(const Tree& t, int b, int32_t node) const {
    if (t.num_slots[node] == 0) return -1;
    if (t.chance[node]) return select_chance(t, node);
    if (params_.rule == Rule::kGumbel) return node == kRoot ? select_gumbel_root(t, b) : select_gumbel_interior(t, node);
    return select_puct(t, node);
  }

  // The first legal slot of a node with the highest score(slot, child, child visits).
  template <typename Score>
  static int argmax_legal(const Tree& t, int32_t node, Score score) {
    size_t first = size_t(t.first_slot[node]);
    int best = -1;
    double best_score = -kInf;
    for (int a = 0; a < t.num_slots[node]; ++a) {
      if (!t.legal[first + a]) continue;
      int32_t c = t.child[first + a];
      double s = score(a, c, c == kUnexpanded ? 0 : t.visits[c]);
      if (s > best_score) {
        best = a;
        best_score = s;
      }
    }
    return best;
  }

  // N counts at least the node's own expansion (AlphaZero's convention): with N = 0 the root's first simulation
  // would score every child by the prior times 0 and take the first legal slot, whatever the prior.
  int select_puct(const Tree& t, int32_t node) const {
    double pb_c = pb_c_[std::max(t.visits[node], 1)];
    double unvisited = t.minmax.normalize(t.value(node), params_.q_range_floor);
    const double* prior = t.prior.data() + t.first_slot[node];
    return argmax_legal(t, node, [&](int a, int32_t c, int visits) {
      double score = pb_c / (double(visits) + 1.0) * prior[a];
      if (visits == 0) return score + unvisited;
      return score + t.minmax.normalize(t.q(node, c, params_.discount), params_.q_range_floor);
    });
  }

  int select_chance(const Tree& t, int32_t node) const {
    const double* prior = t.prior.data() + t.first_slot[node];
    return argmax_legal(t, node, [&](int a, int32_t, int visits) { return prior[a] / (double(visits) + 1.0); });
  }

  // sigma(completed Q) of every slot of a decision node (0 for illegal slots).
  std::vector<double> completed_sigma(const Tree& t, int32_t node) const {
    size_t first = size_t(t.first_slot[node]);
    int w = t.num_slots[node];
    std::vector<double> completed(w, 0.0);
    double sum_visits = 0.0, sum_prior = 0.0, max_visits = 0.0;
    for (int a = 0; a < w; ++a) {
      int32_t c = t.child[first + a];
      if (c != kUnexpanded && t.visits[c] > 0) {
        sum_visits += t.visits[c];
        sum_prior += t.prior[first + a];
        max_visits = std::max(max_visits, double(t.visits[c]));
      }
    }
    double weighted = 0.0;
    for (int a = 0; a < w; ++a) {
      int32_t c = t.child[first + a];
      if (c != kUnexpanded && t.visits[c] > 0)
        weighted += t.prior[first + a] * t.q(node, c, params_.discount) / sum_prior;
    }
    double mixed = sum_visits > 0.0 ? (t.predicted[node] + sum_visits * weighted) / (sum_visits + 1.0) : t.predicted[node];
    double lo = kInf, hi = -kInf;
    for (int a = 0; a < w; ++a) {
      if (!t.legal[first + a]) continue;
      int32_t c = t.child[first + a];
      completed[a] = (c != kUnexpanded && t.visits[c] > 0) ? t.q(node, c, params_.discount) : mixed;
      lo = std::min(lo, completed[a]);
      hi = std::max(hi, completed[a]);
    }
    double scale = (params_.maxvisit_init + max_visits) * params_.value_scale;
    double span = std::max(hi - lo, 1e-8);
    for (int a = 0; a < w; ++a) completed[a] = t.legal[first + a] ? scale * ((completed[a] - lo) / span) : 0.0;
    return completed;
  }

  // softmax(logit + sigma) over the legal slots of a node, into out.
  static void softmax_shifted(const Tree& t, int32_t node, const std::vector<double>& sigma, double* out) {
    size_t first = size_t(t.first_slot[node]);
    int w = t.num_slots[node];
    double top = -kInf;
    for (int a = 0; a < w; ++a)
      if (t.legal[first + a]) top = std::max(top, t.logit[first + a] + sigma[a]);
    double total = 0.0;
    for (int a = 0; a < w; ++a) {
      out[a] = t.legal[first + a] ? std::exp(t.logit[first + a] + sigma[a] - top) : 0.0;
      total += out[a];
    }
    for (int a = 0; a < w; ++a) out[a] = out[a] / total;
  }

  int select_gumbel_root(const Tree& t, int b) const {
    size_t first = size_t(t.first_slot[kRoot]);
    const std::vector<int>& schedule = schedules_[considered_[b]];
    int target = schedule.empty() ? 0 : schedule[std::min(sim_, int(schedule.size()) - 1)];
    std::vector<double> sigma = completed_sigma(t, kRoot);
    int best = -1, fallback = -1;
    double best_score = -kInf, fallback_score = -kInf;
    for (int a = 0; a < width_; ++a) {
      if (!t.legal[first + a]) continue;
      int32_t c = t.child[first + a];
      int visits = c == kUnexpanded ? 0 : t.visits[c];
      double score = t.gumbel[a] + t.logit[first + a] + sigma[a];
      if (visits == target && score > best_score) {
        best = a;
        best_score = score;
      }
      if (score > fallback_score) {
        fallback = a;
        fallback_score = score;
      }
    }
    return best >= 0 ? best : fallback;
  }

  int select_gumbel_interior(const Tree& t, int32_t node) const {
    size_t first = size_t(t.first_slot[node]);
    int w = t.num_slots[node];
    std::vector<double> sigma = completed_sigma(t, node);
    std::vector<double> probs(w);
    softmax_shifted(t, node, sigma, probs.data());
    double total = 0.0;
    for (int a = 0; a < w; ++a) {
      int32_t c = t.child[first + a];
      total += c == kUnexpanded ? 0.0 : double(t.visits[c]);
    }
    return argmax_legal(t, node, [&](int a, int32_t, int visits) { return probs[a] - double(visits) / (1.0 + total); });
  }

  Params params_;
  int width_;
  bool stochastic_;
  int sim_ = 0;
  bool ready_ = false, traversed_ = false;
  std::vector<Tree> trees_;
  std::vector<int> considered_;
  std::vector<double> pb_c_;
  std::vector<std::vector<int>> schedules_;
};

}  // namespace zenzero
