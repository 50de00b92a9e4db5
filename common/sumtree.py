"""A sum tree over N leaves, updated and sampled a batch at a time with numpy (proportional sampling)."""

from __future__ import annotations

import numpy as np


class SumTree:
    def __init__(self, size: int):
        self.leaves = 1
        while self.leaves < size:
            self.leaves *= 2
        self.size = size
        self.nodes = np.zeros(2 * self.leaves, np.float64)  # node 1 is the root; leaves at [leaves, 2 leaves)

    @property
    def total(self) -> float:
        return float(self.nodes[1])

    def values(self, index: np.ndarray) -> np.ndarray:
        return self.nodes[self.leaves + np.asarray(index)]

    def set(self, index: np.ndarray, values: np.ndarray) -> None:
        """Sets the leaves at `index` [N] to `values` [N] (the last wins on repeats) and fixes the sums."""
        node = self.leaves + np.asarray(index, np.int64)
        self.nodes[node] = values
        node = np.unique(node // 2)
        while node[0] >= 1:
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1]
            if node[0] == 1:
                break
            node = np.unique(node // 2)

    def find(self, mass: np.ndarray) -> np.ndarray:
        """Returns, for each mass in [0, total), the leaf whose cumulative range holds it."""
        node = np.ones(len(mass), np.int64)
        mass = np.asarray(mass, np.float64).copy()
        while node[0] < self.leaves:
            left = 2 * node
            left_sum = self.nodes[left]
            go_right = mass >= left_sum
            mass = np.where(go_right, mass - left_sum, mass)
            node = np.where(go_right, left + 1, left)
        index = node - self.leaves
        # rounding can land on an empty leaf at the far right; step back to a non-empty one
        empty = self.nodes[node] <= 0
        if empty.any():
            nonzero = np.flatnonzero(self.nodes[self.leaves:self.leaves + self.size] > 0)
            index[empty] = nonzero[np.minimum(np.searchsorted(nonzero, index[empty]), len(nonzero) - 1)]
        return index
