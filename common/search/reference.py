"""Plain Python MuZero search over B roots at once: the readable reference of the search core.

One simulation traverses every tree to a leaf, makes one batched call of `recurrent_fn` for the B
leaves, then expands and backs up each tree (MuZero pseudocode: pUCT with c1/c2, min-max normalised
Q, discount, Dirichlet noise mixed into the root priors, legal-action masks at the root).

One departure from the MuZero pseudocode, as in LightZero and mctx: an unvisited child is scored with
its parent's value estimate instead of 0, the lowest normalised value there is; otherwise the first
child tried keeps every visit until the prior term of the others outgrows it.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from zenzero.search.types import SearchParams, SearchResult

ROOT = 0
UNEXPANDED = -1

# recurrent_fn(latent [N, D], actions [N]) -> (next latent [N, D], reward [N], logits [N, A], value [N])
RecurrentFn = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


class _MinMax:
    def __init__(self) -> None:
        self.low = math.inf
        self.high = -math.inf

    def update(self, value: float) -> None:
        self.low = min(self.low, value)
        self.high = max(self.high, value)

    def normalize(self, value: float) -> float:
        if self.high > self.low:
            return (value - self.low) / (self.high - self.low)
        return value


class _Tree:
    """One search tree; node ids are expansion order (root 0, simulation s expands node s + 1)."""

    def __init__(self, priors: list[float], legal: list[bool], value: float):
        self.priors = [priors]
        self.predicted = [value]  # the network's value at each node, its estimate before any visit
        self.legal = legal
        self.children = [[UNEXPANDED] * len(priors)]
        self.visits = [0]
        self.value_sum = [0.0]
        self.reward = [0.0]
        self.minmax = _MinMax()

    def value(self, node: int) -> float:
        return self.value_sum[node] / self.visits[node] if self.visits[node] else self.predicted[node]

    def select_child(self, node: int, params: SearchParams) -> int:
        parent_visits = self.visits[node]
        pb_c = math.log((parent_visits + params.pb_c_base + 1.0) / params.pb_c_base) + params.pb_c_init
        pb_c *= math.sqrt(parent_visits)
        unvisited_score = self.minmax.normalize(self.value(node))
        best, best_score = -1, -math.inf
        for action, child in enumerate(self.children[node]):
            if node == ROOT and not self.legal[action]:
                continue
            visits = self.visits[child] if child != UNEXPANDED else 0
            score = pb_c / (visits + 1.0) * self.priors[node][action]
            if visits > 0:
                score += self.minmax.normalize(self.reward[child] + params.discount * self.value(child))
            else:
                score += unvisited_score
            if score > best_score:
                best, best_score = action, score
        return best

    def expand(self, parent: int, action: int, reward: float, priors: list[float], value: float) -> int:
        node = len(self.visits)
        self.children[parent][action] = node
        self.priors.append(priors)
        self.predicted.append(value)
        self.children.append([UNEXPANDED] * len(priors))
        self.visits.append(0)
        self.value_sum.append(0.0)
        self.reward.append(reward)
        return node

    def backup(self, path: list[int], value: float, discount: float) -> None:
        for node in reversed(path):
            self.value_sum[node] += value
            self.visits[node] += 1
            self.minmax.update(self.reward[node] + discount * self.value(node))
            value = self.reward[node] + discount * value


def _softmax(logits: np.ndarray) -> np.ndarray:
    shifted = logits - logits.max(axis=-1, keepdims=True)
    e = np.exp(shifted)
    return e / e.sum(axis=-1, keepdims=True)


def root_priors(logits: np.ndarray, legal_masks: np.ndarray, noise: np.ndarray | None, weight: float) -> np.ndarray:
    """Returns root priors [B, A]: softmax over legal actions, mixed with noise [B, A] if given."""
    masked = np.where(legal_masks, logits, -np.inf)
    priors = _softmax(masked)
    if noise is not None:
        priors = np.where(legal_masks, (1.0 - weight) * priors + weight * noise, 0.0)
    return priors


def search(root_latent: np.ndarray, root_logits: np.ndarray, root_values: np.ndarray, legal_masks: np.ndarray,
           recurrent_fn: RecurrentFn, params: SearchParams, *, noise: np.ndarray | None = None) -> SearchResult:
    """Runs `params.num_simulations` simulations from B roots and returns visit counts and root values.

    root_latent [B, D], root_logits [B, A], root_values [B] (the network's values at the roots),
    legal_masks [B, A] bool, noise [B, A] (Dirichlet samples over the legal actions) or None.
    """
    batch, num_actions = root_logits.shape
    priors = root_priors(root_logits, legal_masks, noise, params.dirichlet_weight)
    trees = [_Tree(priors[b].tolist(), legal_masks[b].tolist(), float(root_values[b])) for b in range(batch)]
    latents = np.empty((batch, params.num_simulations + 1, root_latent.shape[1]), dtype=root_latent.dtype)
    latents[:, ROOT] = root_latent
    rows = np.arange(batch)
    for sim in range(params.num_simulations):
        paths, parents, actions = [], np.empty(batch, dtype=np.int64), np.empty(batch, dtype=np.int64)
        for b, tree in enumerate(trees):
            node, path = ROOT, [ROOT]
            while True:
                action = tree.select_child(node, params)
                child = tree.children[node][action]
                if child == UNEXPANDED:
                    break
                node = child
                path.append(node)
            paths.append(path)
            parents[b], actions[b] = node, action
        next_latent, reward, logits, value = recurrent_fn(latents[rows, parents], actions)
        latents[:, sim + 1] = next_latent
        leaf_priors = _softmax(logits)
        for b, tree in enumerate(trees):
            leaf = tree.expand(int(parents[b]), int(actions[b]), float(reward[b]), leaf_priors[b].tolist(), float(value[b]))
            paths[b].append(leaf)
            tree.backup(paths[b], float(value[b]), params.discount)
    visit_counts = np.zeros((batch, num_actions), dtype=np.int64)
    values = np.empty(batch, dtype=np.float64)
    for b, tree in enumerate(trees):
        for action, child in enumerate(tree.children[ROOT]):
            if child != UNEXPANDED:
                visit_counts[b, action] = tree.visits[child]
        values[b] = tree.value(ROOT)
    return SearchResult(visit_counts=visit_counts, root_values=values)
