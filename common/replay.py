"""Replay of game segments and the MuZero training targets built from it.

Segments are stored back to back in flat arrays: a segment of T steps takes T + 1 rows, the last one
holding its final observation o_T. Every row knows the row of its segment's o_T (`end`) and whether
the episode terminated there, so targets for any sampled position are gathered with array indexing.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from zenzero.messages import Batch, EnvSpec, Segment


class Replay:
    """Flat storage of segments with uniform sampling of positions and oldest-first eviction."""

    def __init__(self, spec: EnvSpec, *, capacity: int, discount: float, unroll_steps: int, td_steps: int,
                 rng: np.random.Generator):
        self.spec = spec
        self.capacity = capacity
        self.discount = discount
        self.unroll_steps = unroll_steps
        self.td_steps = td_steps
        self.rng = rng
        size = 1024
        self.obs = np.zeros((size, *spec.obs_shape), dtype=np.float32)
        self.actions = np.zeros(size, dtype=np.int64)
        self.rewards = np.zeros(size, dtype=np.float32)
        self.policies = np.zeros((size, spec.num_actions), dtype=np.float32)
        self.end = np.zeros(size, dtype=np.int64)          # row of the segment's final observation
        self.terminated = np.zeros(size, dtype=bool)       # the segment's episode terminated at `end`
        self.ids = np.zeros(size, dtype=np.int64)          # global position id of each row
        self.rows = 0                                      # rows in use
        self.segments: deque[tuple[int, int, int]] = deque()  # (first row, rows, sampleable positions)
        self.sampleable = np.zeros(0, dtype=np.int64)       # rows that can be sampled
        self.num_positions = 0                              # sampleable positions stored
        self.next_id = 0
        self.evicted_positions = 0
        self.inserted_positions = 0

    def insert(self, segment: Segment) -> int:
        """Stores a validated segment; returns the number of sampleable positions it added."""
        steps = segment.num_steps
        n_rows = steps + 1
        self._reserve(self.rows + n_rows)
        rows = slice(self.rows, self.rows + n_rows)
        self.obs[rows] = segment.obs
        self.actions[rows] = np.append(segment.actions, 0)
        self.rewards[rows] = np.append(segment.rewards, 0.0)
        self.policies[rows] = np.vstack([segment.policies, np.zeros((1, self.spec.num_actions), np.float32)])
        self.end[rows] = self.rows + steps
        self.terminated[rows] = segment.terminated
        self.ids[rows] = np.arange(self.next_id, self.next_id + n_rows)
        self.segments.append((self.rows, n_rows, segment.num_positions))
        self.sampleable = np.concatenate([self.sampleable, np.arange(self.rows, self.rows + segment.num_positions)])
        self.rows += n_rows
        self.next_id += n_rows
        self.num_positions += segment.num_positions
        self.inserted_positions += segment.num_positions
        self._evict()
        return segment.num_positions

    def _reserve(self, rows: int) -> None:
        size = self.obs.shape[0]
        if rows <= size:
            return
        while size < rows:
            size *= 2
        for name in ("obs", "actions", "rewards", "policies", "end", "terminated", "ids"):
            old = getattr(self, name)
            new = np.zeros((size, *old.shape[1:]), dtype=old.dtype)
            new[: self.rows] = old[: self.rows]
            setattr(self, name, new)

    def _evict(self) -> None:
        dropped_rows = 0
        while self.num_positions > self.capacity and len(self.segments) > 1:
            _, n_rows, positions = self.segments.popleft()
            dropped_rows += n_rows
            self.num_positions -= positions
            self.evicted_positions += positions
        if dropped_rows == 0:
            return
        for name in ("obs", "actions", "rewards", "policies", "end", "terminated", "ids"):
            array = getattr(self, name)
            array[: self.rows - dropped_rows] = array[dropped_rows: self.rows]
        self.rows -= dropped_rows
        self.end[: self.rows] -= dropped_rows
        self.segments = deque((first - dropped_rows, n, p) for first, n, p in self.segments)
        self.sampleable = self.sampleable[self.sampleable >= dropped_rows] - dropped_rows

    def sample(self, batch_size: int, batch_id: int, sender: str) -> Batch:
        """Returns a batch of `batch_size` positions drawn uniformly, with their unrolled targets."""
        if self.num_positions == 0:
            raise ValueError("the replay is empty")
        rows = self.sampleable[self.rng.integers(0, len(self.sampleable), size=batch_size)]
        return self.targets(rows, batch_id, sender)

    def targets(self, start: np.ndarray, batch_id: int, sender: str) -> Batch:
        """Returns the training targets of positions at rows `start` [B] (see `Batch`)."""
        k_steps, n = self.unroll_steps, self.td_steps
        end = self.end[start][:, None]                               # [B, 1]
        terminated = self.terminated[start][:, None]                 # [B, 1]
        pos = start[:, None] + np.arange(k_steps + 1)[None, :]       # [B, K+1]
        inside = pos < end                                           # an action was taken at pos
        safe = np.minimum(pos, end)

        actions = np.where(inside[:, :k_steps], self.actions[safe[:, :k_steps]],
                           self.rng.integers(0, self.spec.num_actions, size=(len(start), k_steps)))
        target_rewards = np.where(inside[:, :k_steps], self.rewards[safe[:, :k_steps]], 0.0)
        reward_weights = (inside[:, :k_steps] | terminated).astype(np.float32)

        target_policies = self.policies[safe] * inside[..., None]
        policy_weights = inside.astype(np.float32)

        window = pos[..., None] + np.arange(n)                       # [B, K+1, n]
        in_window = window < end[..., None]
        gathered = self.rewards[np.minimum(window, end[..., None])] * in_window
        value_partial = (gathered * self.discount ** np.arange(n)).sum(-1)
        boot = np.minimum(pos + n, end)
        bootstrap_discount = np.where(inside, self.discount ** (boot - pos).astype(np.float64), 0.0)
        bootstrap_discount = np.where(inside & (boot == end) & terminated, 0.0, bootstrap_discount)
        value_weights = (inside | terminated).astype(np.float32)

        return Batch(
            sender=sender, batch_id=batch_id,
            obs=self.obs[start],
            actions=actions.astype(np.int64),
            target_rewards=target_rewards.astype(np.float32),
            reward_weights=reward_weights,
            target_policies=target_policies.astype(np.float32),
            policy_weights=policy_weights,
            value_partial=value_partial.astype(np.float32),
            bootstrap_obs=self.obs[np.where(inside, boot, safe)],
            bootstrap_discount=bootstrap_discount.astype(np.float32),
            value_weights=value_weights,
            positions=self.ids[start],
        )
