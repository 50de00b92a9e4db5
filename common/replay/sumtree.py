"""Trees over N leaves, updated and read a batch at a time with numpy: a sum tree for proportional sampling
and a max tree for the largest priority stored."""

from __future__ import annotations

import numpy as np


class _Tree:
    """A complete binary tree of `reduce` over its leaves; node 1 is the root, leaves at [leaves, 2 leaves)."""

    reduce = staticmethod(np.add)

    def __init__(self, size: int):
        self.leaves = 1
        while self.leaves < size:
            self.leaves *= 2
        self.size = size
        self.nodes = np.zeros(2 * self.leaves, np.float64)

    @property
    def total(self) -> float:
        """Returns the reduction over every leaf (the sum, or the maximum)."""
        return float(self.nodes[1])

    def values(self, index: np.ndarray) -> np.ndarray:
        return self.nodes[self.leaves + np.asarray(index)]

    def set(self, index: np.ndarray, values: np.ndarray) -> None:
        """Sets the leaves at `index` [N] to `values` [N] (the last wins on repeats) and fixes the nodes above."""
        node = self.leaves + np.asarray(index, np.int64)
        if node.size == 0:
            return
        self.nodes[node] = values
        node = np.unique(node // 2)
        while node[0] >= 1:
            self.nodes[node] = self.reduce(self.nodes[2 * node], self.nodes[2 * node + 1])
            if node[0] == 1:
                break
            node = np.unique(node // 2)


class SumTree(_Tree):
    reduce = staticmethod(np.add)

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


class MaxTree(_Tree):
    """`total` is the largest leaf (0 when every leaf is 0)."""

    reduce = staticmethod(np.maximum)
