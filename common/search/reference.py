"""Plain Python twin of the C++ search core (`core/tree.h`, `core/batch.h`): the readable reference and
the oracle of the equivalence tests. Same interface as `zenzero.search._core.Batch`, same arithmetic in
the same order, so visit counts match exactly and values to rounding.

What the trees do (all variants):
- pUCT (MuZero): score = pb_c * sqrt(N) / (n + 1) * prior + normalise(Q), with pb_c = log((N + c2 + 1) / c2) +
  c1, N the parent's visits but at least 1 (the root's first simulation follows the prior), and Q min-max
  normalised over the tree. An unvisited child is scored with its parent's value, normalised like its
  siblings' Q, instead of 0 (the lowest normalised value); otherwise the first child tried keeps every visit
  until the prior term of the others outgrows it. LightZero's trees do much the same (the mean of the parent's
  Q and its visited children's; at the root, of the visited children's alone); mctx's MuZero policy does not
  (`qtransform_by_parent_and_siblings` scores an unvisited child with the lowest of the parent's value and its
  children's Q, which normalises to 0).
- Gumbel (Gumbel MuZero): at the root, sequential halving over the top actions by gumbel + logits +
  sigma(completed Q); inside the tree, argmax of softmax(logits + sigma(completed Q)) - n / (1 + sum n).
- Chance nodes (Stochastic MuZero): the outcome maximising sigma(c) / (n(c) + 1), which makes the outcome
  counts follow the predicted probabilities; no reward or discount on the decision -> chance edge.
- Value prefix (EfficientZero): reward of an edge = prefix(child) - prefix(parent), or prefix(child)
  where the parent reset the prefix.
- Terminal nodes (AlphaZero with a simulator): no children; visiting one again backs up its value.
- Two players: a node's value is seen from its player to move; Q flips sign across a change of player.
"""

from __future__ import annotations

import math

import numpy as np

ROOT = 0
UNEXPANDED = -1
INF = math.inf


def considered_visits(num_considered: int, num_simulations: int) -> list[int]:
    """Gumbel MuZero's schedule: simulation s visits a considered root action that has seq[s] visits."""
    if num_considered <= 1:
        return list(range(num_simulations))
    log2max = int(math.ceil(math.log2(num_considered)))
    seq: list[int] = []
    visits = [0] * num_considered
    considered = num_considered
    while len(seq) < num_simulations:
        extra = max(1, int(num_simulations / (log2max * considered)))
        for _ in range(extra):
            seq.extend(visits[:considered])
            for i in range(considered):
                visits[i] += 1
        considered = max(2, considered // 2)
    return seq[:num_simulations]


def _check_finite(name: str, array: np.ndarray, allow_neg_inf: bool = False) -> None:
    if allow_neg_inf:
        if np.isnan(array).any() or np.isposinf(array).any():
            raise ValueError(f"{name}: contains NaN or +inf values")
    elif not np.isfinite(array).all():
        raise ValueError(f"{name}: contains NaN or infinite values")


class _MinMax:
    def __init__(self) -> None:
        self.low = INF
        self.high = -INF

    def update(self, v: float) -> None:
        if v < self.low:
            self.low = v
        if v > self.high:
            self.high = v

    def normalize(self, v: float, floor: float) -> float:
        return (v - self.low) / max(self.high - self.low, floor) if self.high > self.low else v


class _Tree:
    def __init__(self) -> None:
        self.slots: list[list[int]] = []    # per node: child ids per slot
        self.prior: list[list[float]] = []
        self.logit: list[list[float]] = []
        self.legal: list[list[bool]] = []
        self.visits: list[int] = []
        self.parent: list[int] = []
        self.player: list[int] = []
        self.value_sum: list[float] = []
        self.reward: list[float] = []
        self.predicted: list[float] = []
        self.prefix: list[float] = []
        self.terminal: list[bool] = []
        self.chance: list[bool] = []
        self.reset: list[bool] = []
        self.minmax = _MinMax()
        self.path: list[int] = []
        self.leaf_parent = UNEXPANDED
        self.leaf_slot = -1
        self.revisit = UNEXPANDED
        self.two_player = False
        self.gumbel: list[float] = []

    def value(self, n: int) -> float:
        return self.value_sum[n] / self.visits[n] if self.visits[n] else self.predicted[n]

    def q(self, p: int, c: int, discount: float) -> float:
        sign = 1.0 if self.player[c] == self.player[p] else -1.0
        disc = 1.0 if self.chance[c] else discount
        return self.reward[c] + disc * sign * self.value(c)

    def add_node(self, logits, mask, *, parent: int = UNEXPANDED, slot: int = -1, predicted: float = 0.0,
                 reward: float = 0.0, prefix: float = 0.0, terminal: bool = False, chance: bool = False,
                 reset: bool = False, player: int = 0) -> int:
        """Adds a node whose priors are softmax(logits) over the legal slots (`mask`), as the core's
        `Tree::add_node` with its `NewNode`; returns its id."""
        n = len(self.visits)
        width = len(logits)
        self.visits.append(0)
        self.parent.append(parent)
        self.player.append(player)
        self.value_sum.append(0.0)
        self.reward.append(reward)
        self.predicted.append(predicted)
        self.prefix.append(prefix)
        self.terminal.append(terminal)
        self.chance.append(chance)
        self.reset.append(reset)
        if terminal:
            self.slots.append([])
            self.prior.append([])
            self.logit.append([])
            self.legal.append([])
        else:
            top = -INF
            for a in range(width):
                if mask[a] and logits[a] > top:
                    top = logits[a]
            exps = [math.exp(logits[a] - top) if mask[a] else 0.0 for a in range(width)]
            total = 0.0
            for e in exps:
                total += e
            self.prior.append([e / total if total > 0.0 else 0.0 for e in exps])
            self.logit.append([logits[a] - top if mask[a] else -INF for a in range(width)])
            self.slots.append([UNEXPANDED] * width)
            self.legal.append([bool(m) for m in mask])
        if parent != UNEXPANDED:
            self.slots[parent][slot] = n
        return n

    def backup(self, v: float, discount: float) -> None:
        path = self.path
        for i in range(len(path) - 1, -1, -1):
            n = path[i]
            self.value_sum[n] += v
            self.visits[n] += 1
            if i > 0:
                p = path[i - 1]
                self.minmax.update(self.q(p, n, discount))
                sign = 1.0 if self.player[n] == self.player[p] else -1.0
                disc = 1.0 if self.chance[n] else discount
                v = self.reward[n] + disc * sign * v


class ReferenceBatch:
    """B search trees in plain Python; see the module docstring and `zenzero.search._core.Batch`."""

    def __init__(self, batch: int, width: int, num_simulations: int, discount: float, pb_c_init: float,
                 pb_c_base: float, gumbel: bool, max_considered: int, maxvisit_init: float, value_scale: float,
                 value_prefix: bool, stochastic: bool, q_range_floor: float = 0.0):
        if batch < 1 or width < 1 or num_simulations < 1:
            raise ValueError("batch, width and num_simulations must be >= 1")
        self.batch, self.width, self.num_simulations = batch, width, num_simulations
        self.discount, self.pb_c_init, self.pb_c_base = discount, pb_c_init, pb_c_base
        self.gumbel_rule, self.max_considered = gumbel, max_considered
        self.maxvisit_init, self.value_scale = maxvisit_init, value_scale
        self.value_prefix, self.stochastic = value_prefix, stochastic
        self.q_range_floor = q_range_floor
        self.trees: list[_Tree] = []
        self.sim = 0
        self.ready = self.traversed = False
        self.leaf_parent = np.zeros(batch, np.int64)
        self.leaf_slot = np.zeros(batch, np.int64)
        self.new_node = np.zeros(batch, np.int64)
        self.needs_eval = np.zeros(batch, bool)
        self.parent_chance = np.zeros(batch, bool)
        self.depth = np.zeros(batch, np.int32)
        self.leaf_parent_row = np.zeros(batch, np.int64)
        self.new_node_row = np.zeros(batch, np.int64)

    def reset(self, logits, values, legal, to_play, gumbel=None) -> None:
        _check_finite("logits", logits, allow_neg_inf=True)
        _check_finite("values", values)
        if gumbel is not None:
            _check_finite("gumbel", gumbel)
        self.sim = 0
        self.ready, self.traversed = True, False
        self.trees, self.considered, self.schedules = [], [], {}
        for b in range(self.batch):
            t = _Tree()
            t.two_player = int(to_play[b]) >= 0
            t.add_node([float(x) for x in logits[b]], legal[b].tolist(), predicted=float(values[b]), reset=True,
                       player=int(to_play[b]) if t.two_player else 0)
            t.gumbel = [float(x) for x in gumbel[b]] if gumbel is not None else [0.0] * self.width
            m = min(self.max_considered, int(np.count_nonzero(legal[b])))
            self.considered.append(m)
            if m not in self.schedules:
                self.schedules[m] = considered_visits(m, self.num_simulations)
            self.trees.append(t)

    def traverse(self) -> None:
        if not self.ready or self.sim >= self.num_simulations:
            raise ValueError("traverse: no simulation left (call reset first)")
        if self.traversed:
            raise ValueError("traverse: call expand after each traverse")
        self.traversed = True
        for b, t in enumerate(self.trees):
            t.path = [ROOT]
            t.revisit = UNEXPANDED
            node = ROOT
            while True:
                slot = self._select(t, b, node)
                if slot < 0:
                    t.revisit = node
                    break
                c = t.slots[node][slot]
                if c == UNEXPANDED:
                    t.leaf_parent, t.leaf_slot = node, slot
                    break
                t.path.append(c)
                if t.terminal[c]:
                    t.revisit = c
                    break
                node = c
            fresh = t.revisit == UNEXPANDED
            self.needs_eval[b] = fresh
            self.leaf_parent[b] = t.leaf_parent if fresh else t.revisit
            self.leaf_slot[b] = t.leaf_slot if fresh else -1
            self.new_node[b] = len(t.visits)
            self.parent_chance[b] = t.chance[self.leaf_parent[b]]
            self.depth[b] = len(t.path) - (0 if fresh else 1)
        rows = np.arange(self.batch, dtype=np.int64)
        self.leaf_parent_row[:] = self.leaf_parent * self.batch + rows
        self.new_node_row[:] = self.new_node * self.batch + rows

    def path_slots(self, max_depth: int) -> np.ndarray:
        if not self.ready:
            raise ValueError("path_slots: call reset first")
        out = np.full((self.batch, max_depth), -1, np.int64)
        for b, t in enumerate(self.trees):
            slots = [t.slots[t.parent[n]].index(n) for n in t.path[1:]]
            if t.revisit == UNEXPANDED:
                slots.append(t.leaf_slot)
            out[b, : min(len(slots), max_depth)] = slots[:max_depth]
        return out

    def expand(self, logits, values, rewards, legal=None, terminal=None, reset=None) -> None:
        _check_finite("logits", logits, allow_neg_inf=True)
        _check_finite("values", values)
        _check_finite("rewards", rewards)
        if not self.traversed:
            raise ValueError("expand: call traverse first")
        self.traversed = False
        for b, t in enumerate(self.trees):
            if t.revisit != UNEXPANDED:
                t.backup(t.value(t.revisit), self.discount)
                continue
            par = t.leaf_parent
            is_chance = self.stochastic and not t.chance[par]
            who = t.player[par] if is_chance else (1 - t.player[par] if t.two_player else t.player[par])
            value = float(values[b])
            rew = float(rewards[b])
            pre = 0.0
            if self.value_prefix:
                pre = float(rewards[b])
                rew = pre if t.reset[par] else pre - t.prefix[par]
            mask = legal[b].tolist() if legal is not None else [True] * self.width
            n = t.add_node([float(x) for x in logits[b]], mask, parent=par, slot=t.leaf_slot, predicted=value,
                           reward=rew, prefix=pre, terminal=bool(terminal[b]) if terminal is not None else False,
                           chance=is_chance, reset=bool(reset[b]) if reset is not None else False, player=who)
            t.path.append(n)
            t.backup(value, self.discount)
        self.sim += 1

    def results(self):
        if not self.ready:
            raise ValueError("results: call reset first")
        b_, w = self.batch, self.width
        visits = np.zeros((b_, w), np.int64)
        root_values = np.zeros(b_, np.float64)
        q = np.zeros((b_, w), np.float64)
        policy = np.zeros((b_, w), np.float64)
        action = np.zeros(b_, np.int64)
        for b, t in enumerate(self.trees):
            most, best = -1, 0
            for a in range(w):
                c = t.slots[ROOT][a]
                visits[b, a] = 0 if c == UNEXPANDED else t.visits[c]
                q[b, a] = 0.0 if c == UNEXPANDED or t.visits[c] == 0 else t.q(ROOT, c, self.discount)
                if t.legal[ROOT][a] and visits[b, a] > most:
                    most, best = int(visits[b, a]), a
            total = int(visits[b].sum())
            root_values[b] = t.value(ROOT)
            if self.gumbel_rule:
                sigma = self._completed_sigma(t, ROOT)
                policy[b] = self._softmax_shifted(t, ROOT, sigma)
                best_score = -INF
                for a in range(w):
                    if not t.legal[ROOT][a] or visits[b, a] != most:
                        continue
                    s = t.gumbel[a] + t.logit[ROOT][a] + sigma[a]
                    if s > best_score:
                        best_score, best = s, a
            else:
                policy[b] = visits[b] / total if total > 0 else 0.0
            action[b] = best
        return visits, root_values, q, policy, action

    # selection rules

    def _select(self, t: _Tree, b: int, node: int) -> int:
        if not t.slots[node]:
            return -1
        if t.chance[node]:
            return self._select_chance(t, node)
        if self.gumbel_rule:
            return self._select_gumbel_root(t, b) if node == ROOT else self._select_gumbel_interior(t, node)
        return self._select_puct(t, node)

    def _select_puct(self, t: _Tree, node: int) -> int:
        n = float(max(t.visits[node], 1))  # the node's own expansion counts (see batch.h's select_puct)
        pb_c = math.log((n + self.pb_c_base + 1.0) / self.pb_c_base) + self.pb_c_init
        pb_c *= math.sqrt(n)
        unvisited = t.minmax.normalize(t.value(node), self.q_range_floor)
        best, best_score = -1, -INF
        for a, c in enumerate(t.slots[node]):
            if not t.legal[node][a]:
                continue
            visits = 0 if c == UNEXPANDED else t.visits[c]
            score = pb_c / (float(visits) + 1.0) * t.prior[node][a]
            if visits > 0:
                score += t.minmax.normalize(t.q(node, c, self.discount), self.q_range_floor)
            else:
                score += unvisited
            if score > best_score:
                best, best_score = a, score
        return best

    def _select_chance(self, t: _Tree, node: int) -> int:
        best, best_score = -1, -INF
        for a, c in enumerate(t.slots[node]):
            if not t.legal[node][a]:
                continue
            visits = 0 if c == UNEXPANDED else t.visits[c]
            score = t.prior[node][a] / (float(visits) + 1.0)
            if score > best_score:
                best, best_score = a, score
        return best

    def _completed_sigma(self, t: _Tree, node: int) -> list[float]:
        slots = t.slots[node]
        w = len(slots)
        completed = [0.0] * w
        sum_visits = sum_prior = max_visits = 0.0
        for a, c in enumerate(slots):
            if c != UNEXPANDED and t.visits[c] > 0:
                sum_visits += t.visits[c]
                sum_prior += t.prior[node][a]
                max_visits = max(max_visits, float(t.visits[c]))
        weighted = 0.0
        for a, c in enumerate(slots):
            if c != UNEXPANDED and t.visits[c] > 0:
                weighted += t.prior[node][a] * t.q(node, c, self.discount) / sum_prior
        mixed = (((t.predicted[node] + sum_visits * weighted) / (sum_visits + 1.0)) if sum_visits > 0.0
                 else t.predicted[node])
        lo, hi = INF, -INF
        for a, c in enumerate(slots):
            if not t.legal[node][a]:
                continue
            completed[a] = t.q(node, c, self.discount) if c != UNEXPANDED and t.visits[c] > 0 else mixed
            lo = min(lo, completed[a])
            hi = max(hi, completed[a])
        scale = (self.maxvisit_init + max_visits) * self.value_scale
        span = max(hi - lo, 1e-8)
        return [scale * ((completed[a] - lo) / span) if t.legal[node][a] else 0.0 for a in range(w)]

    @staticmethod
    def _softmax_shifted(t: _Tree, node: int, sigma: list[float]) -> list[float]:
        legal, logit = t.legal[node], t.logit[node]
        top = -INF
        for a in range(len(legal)):
            if legal[a]:
                top = max(top, logit[a] + sigma[a])
        out = [math.exp(logit[a] + sigma[a] - top) if legal[a] else 0.0 for a in range(len(legal))]
        total = 0.0
        for x in out:
            total += x
        return [x / total for x in out]

    def _select_gumbel_root(self, t: _Tree, b: int) -> int:
        schedule = self.schedules[self.considered[b]]
        target = schedule[min(self.sim, len(schedule) - 1)] if schedule else 0
        sigma = self._completed_sigma(t, ROOT)
        best = fallback = -1
        best_score = fallback_score = -INF
        for a, c in enumerate(t.slots[ROOT]):
            if not t.legal[ROOT][a]:
                continue
            visits = 0 if c == UNEXPANDED else t.visits[c]
            score = t.gumbel[a] + t.logit[ROOT][a] + sigma[a]
            if visits == target and score > best_score:
                best, best_score = a, score
            if score > fallback_score:
                fallback, fallback_score = a, score
        return best if best >= 0 else fallback

    def _select_gumbel_interior(self, t: _Tree, node: int) -> int:
        sigma = self._completed_sigma(t, node)
        probs = self._softmax_shifted(t, node, sigma)
        total = 0.0
        for c in t.slots[node]:
            total += 0.0 if c == UNEXPANDED else float(t.visits[c])
        best, best_score = -1, -INF
        for a, c in enumerate(t.slots[node]):
            if not t.legal[node][a]:
                continue
            visits = 0.0 if c == UNEXPANDED else float(t.visits[c])
            score = probs[a] - visits / (1.0 + total)
            if score > best_score:
                best, best_score = a, score
        return best
