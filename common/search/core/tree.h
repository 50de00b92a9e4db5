// Batched search trees: the compute half of zenzero's search core.
//
// One Batch holds B trees. A simulation is traverse() (every tree to a leaf) -> one batched network
// call in Python -> expand() (add the leaves, back up). Every search variant runs on these trees:
//   - selection: pUCT with min-max normalised Q (MuZero), or Gumbel (sequential halving at the root,
//     deterministic improved-policy selection inside);
//   - decision nodes with C children whose priors come from logits (A actions, or K sampled ones),
//     and chance nodes whose children are chance outcomes chosen by argmax sigma(c) / (N(c) + 1);
//   - rewards given per edge, or value prefixes with a reset flag (EfficientZero);
//   - terminal leaves with a known value and legal masks at any node (AlphaZero with a simulator);
//   - two-player games: each node's value is seen from the player to move there.
// The Python reference (zenzero/search/reference.py) implements the same arithmetic in the same order;
// the tests compare the two.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

namespace zenzero {

constexpr int32_t kRoot = 0;
constexpr int32_t kUnexpanded = -1;
constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Rule : int { kPuct = 0, kGumbel = 1 };

struct Params {
  int num_simulations = 50;
  double discount = 0.997;
  double pb_c_init = 1.25;
  double pb_c_base = 19652.0;
  Rule rule = Rule::kPuct;
  int max_considered = 16;       // Gumbel: actions considered at the root
  double maxvisit_init = 50.0;   // Gumbel: sigma(q) = (maxvisit_init + max N) * value_scale * q
  double value_scale = 0.1;
  bool value_prefix = false;     // EfficientZero: rewards are value prefixes
  double q_range_floor = 0.0;    // pUCT: the smallest Q range the min-max normalisation divides by
};

struct MinMax {
  double low = kInf;
  double high = -kInf;
  void update(double v) {
    if (v < low) low = v;
    if (v > high) high = v;
  }
  // Q spread over [0, 1], dividing by at least `floor`: a tree whose values differ by less than the floor
  // keeps those differences small (EfficientZero's value_delta_max), instead of stretching noise to [0, 1]
  double normalize(double v, double floor) const {
    return high > low ? (v - low) / std::max(high - low, floor) : v;
  }
};

// What a node is given when it is added, besides its priors: where it hangs and what is known of it.
struct NewNode {
  int32_t parent = kUnexpanded;  // the node it is a child of (kUnexpanded: a root)
  int32_t slot = -1;             // the parent's slot it fills
  double predicted = 0.0;        // the value predicted for it, seen from `player`
  double reward = 0.0;           // the reward of the edge into it
  double prefix = 0.0;           // the value prefix there (EfficientZero)
  bool terminal = false;         // a terminal state: no slots, its value is `predicted`
  bool chance = false;           // a chance node (Stochastic MuZero): its slots are chance outcomes
  bool reset = false;            // the value prefix starts again below it
  int32_t player = 0;            // the player to move there
};

struct Tree {
  // per node
  std::vector<int32_t> first_slot, num_slots, visits, parent, player;
  std::vector<double> value_sum, reward, predicted, prefix;
  std::vector<uint8_t> terminal, chance, reset;
  // per child slot
  std::vector<double> prior, logit;
  std::vector<int32_t> child;
  std::vector<uint8_t> legal;
  MinMax minmax;
  std::vector<int32_t> path;  // last traversal: node ids from the root, then the slot chosen at the leaf
  int32_t leaf_parent = kUnexpanded, leaf_slot = -1, revisit = kUnexpanded;
  bool two_player = false;
  std::vector<double> gumbel;  // root only

  void clear(int reserve_nodes, int width) {
    for (auto* v : {&first_slot, &num_slots, &visits, &parent, &player}) { v->clear(); v->reserve(reserve_nodes); }
    for (auto* v : {&value_sum, &reward, &predicted, &prefix}) { v->clear(); v->reserve(reserve_nodes); }
    for (auto* v : {&terminal, &chance, &reset}) { v->clear(); v->reserve(reserve_nodes); }
    prior.clear(); logit.clear(); child.clear(); legal.clear();
    prior.reserve(size_t(reserve_nodes) * width);
    logit.reserve(size_t(reserve_nodes) * width);
    child.reserve(size_t(reserve_nodes) * width);
    legal.reserve(size_t(reserve_nodes) * width);
    minmax = MinMax();
    path.clear();
  }

  double value(int32_t n) const { return visits[n] ? value_sum[n] / visits[n] : predicted[n]; }

  // Q of a child seen from the player to move at its parent.
  double q(int32_t parent_node, int32_t c, double discount) const {
    double sign = (player[c] == player[parent_node]) ? 1.0 : -1.0;
    double disc = chance[c] ? 1.0 : discount;
    return reward[c] + disc * sign * value(c);
  }

  // Adds the node `node` with `width` slots whose priors are softmax(logits) over the legal slots (`mask`).
  int32_t add_node(const NewNode& node, const float* logits, const uint8_t* mask, int width) {
    int32_t n = int32_t(visits.size());
    first_slot.push_back(int32_t(prior.size()));
    num_slots.push_back(node.terminal ? 0 : width);
    visits.push_back(0);
    parent.push_back(node.parent);
    player.push_back(node.player);
    value_sum.push_back(0.0);
    reward.push_back(node.reward);
    predicted.push_back(node.predicted);
    prefix.push_back(node.prefix);
    terminal.push_back(node.terminal);
    chance.push_back(node.chance);
    reset.push_back(node.reset);
    if (!node.terminal) {
      double top = -kInf;
      for (int a = 0; a < width; ++a)
        if (mask[a] && double(logits[a]) > top) top = double(logits[a]);
      double total = 0.0;
      size_t base = prior.size();
      for (int a = 0; a < width; ++a) {
        double e = mask[a] ? std::exp(double(logits[a]) - top) : 0.0;
        prior.push_back(e);
        logit.push_back(mask[a] ? double(logits[a]) - top : -kInf);
        child.push_back(kUnexpanded);
        legal.push_back(mask[a]);
        total += e;
      }
      for (int a = 0; a < width; ++a) prior[base + a] = total > 0.0 ? prior[base + a] / total : 0.0;
    }
    if (node.parent != kUnexpanded) child[size_t(first_slot[node.parent]) + node.slot] = n;
    return n;
  }

  void backup(double v, double discount) {
    for (int i = int(path.size()) - 1; i >= 0; --i) {
      int32_t n = path[i];
      value_sum[n] += v;
      visits[n] += 1;
      if (i > 0) {
        int32_t p = path[i - 1];
        minmax.update(q(p, n, discount));
        double sign = (player[n] == player[p]) ? 1.0 : -1.0;
        double disc = chance[n] ? 1.0 : discount;
        v = reward[n] + disc * sign * v;
      }
    }
  }
};

// Gumbel MuZero's schedule of root visits: simulation s visits a considered action with sequence[s] visits.
inline std::vector<int> considered_visits(int num_considered, int num_simulations) {
  std::vector<int> seq;
  if (num_considered <= 1) {
    for (int s = 0; s < num_simulations; ++s) seq.push_back(s);
    return seq;
  }
  int log2max = int(std::ceil(std::log2(double(num_considered))));
  std::vector<int> visits(num_considered, 0);
  int considered = num_considered;
  while (int(seq.size()) < num_simulations) {
    int extra = std::max(1, int(double(num_simulations) / (double(log2max) * double(considered))));
    for (int r = 0; r < extra; ++r) {
      for (int i = 0; i < considered; ++i) seq.push_back(visits[i]);
      for (int i = 0; i < considered; ++i) visits[i] += 1;
    }
    considered = std::max(2, considered / 2);
  }
  seq.resize(num_simulations);
  return seq;
}

}  // namespace zenzero
