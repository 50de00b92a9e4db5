"""Replay of game segments with priorities, and the MuZero training targets built from it.

Segments are written one after the other into a ring of rows: a segment of T steps takes T + 1 rows,
the last holding its final observation o_T, and never wraps (if it does not fit before the end of the
ring, writing starts again at row 0). Every row knows the row of its segment's o_T (`end`), so the
trajectory after any sampled position is gathered with array indexing, and the pure functions of
`zenzero.replay.targets` compute the targets from it. The oldest segments are evicted first, when the
positions stored would exceed `capacity` or the ring needs their rows.

Value targets are n-step returns bootstrapped from the search value stored with the position n steps on
(the MuZero paper's targets when reanalyze is off; with EfficientZero's off-policy correction, n shrinks
with the position's age); the arranger replaces the bootstraps of reanalyzed positions with a
reanalyzer's fresh values (`value_parts`), and a learner with a target network asks for the bootstrap
observations (`BOOTSTRAPS`) to recompute them. So a batch carries one observation per sampled position
unless a loss term asks for more. Reward targets are the rewards, or EfficientZero's value prefixes. Both
targets are linear in the rewards: a learner that adds rewards of its own (RND's intrinsic reward) asks for
the observations after the actions they count and the coefficients (`NEXT_OBS`, `intrinsic_parts`).

Each sampleable position has a priority; sampling is proportional to priority^alpha through a sum tree
(uniform when priorities are off), with importance weights (N P(i))^-beta normalised by the batch's
largest. New positions get the largest priority stored now (a max tree; 1 in an empty replay). A
position's id is `lap * rows + row`: ids grow with insertion order, and updates for evicted positions
are recognised.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from zenzero.bus.messages import BOOTSTRAPS, NEXT_OBS, UNROLL_OBS, Batch, Segment
from zenzero.config import Config, ConfigError
from zenzero.replay import targets as target_maths
from zenzero.replay.sumtree import MaxTree, SumTree
from zenzero.specs import DataSpec

PRIORITY_EPS = 1e-6
_ROW_FIELDS = ("obs", "actions", "rewards", "values", "policies", "sampled", "chances", "legal", "to_play", "end",
               "terminated", "ids", "priority")


class Replay:
    @classmethod
    def of_config(cls, spec: DataSpec, config: Config, rng: np.random.Generator, *,
                  prioritized: bool | None = None, capacity: int | None = None) -> "Replay":
        """Returns the replay the arranger of `config` keeps (`prioritized`, `capacity` None: the arranger's)."""
        acfg, algo = config.arranger, config.algorithm
        if prioritized is None:
            prioritized = acfg.prioritized
        return cls(spec, capacity=acfg.capacity if capacity is None else capacity, discount=algo.discount,
                   unroll_steps=algo.unroll_steps, td_steps=algo.td_steps, rng=rng, prioritized=prioritized,
                   alpha=acfg.priority_alpha, value_prefix_horizon=algo.value_prefix_horizon,
                   off_policy_age=algo.off_policy_correction_age)

    def __init__(self, spec: DataSpec, *, capacity: int, discount: float, unroll_steps: int, td_steps: int,
                 rng: np.random.Generator, prioritized: bool = False, alpha: float = 0.6,
                 value_prefix_horizon: int = 0, off_policy_age: int = 0):
        self.spec = spec
        self.capacity = capacity
        self.discount = discount
        self.unroll_steps = unroll_steps
        self.td_steps = td_steps
        self.value_prefix_horizon = value_prefix_horizon
        self.off_policy_age = off_policy_age
        self.rng = rng
        self.prioritized = prioritized
        self.alpha = alpha
        self.rows = 2 * capacity + 1024
        env, action = spec.env, spec.action
        try:
            self.obs = np.zeros((self.rows, *env.obs_shape), env.obs_dtype)
        except MemoryError:
            need = self.rows * np.dtype(env.obs_dtype).itemsize * int(np.prod(env.obs_shape))
            raise ConfigError(f"arranger.capacity: {capacity:,} positions need {need / 2**30:.1f} GiB for the replay's "
                              f"observations {list(env.obs_shape)} {env.obs_dtype} ({self.rows:,} rows), more than "
                              "this machine can allocate; lower arranger.capacity") from None
        self.actions = np.zeros((self.rows, *action.shape), action.dtype)
        self.rewards = np.zeros(self.rows, np.float32)
        self.values = np.zeros(self.rows, np.float32)  # search value at each observation
        self.policies = np.zeros((self.rows, spec.policy_size), np.float32)
        # the K sampled actions of each position (sampled search) and the chance outcome after each action
        self.sampled = np.zeros((self.rows if spec.num_sampled else 0, spec.num_sampled, *action.shape), action.dtype)
        self.chances = np.zeros(self.rows if env.num_chance_outcomes else 0, np.int64)
        self.legal = np.ones((self.rows, spec.legal_size), bool)  # legal actions (for reanalyze's searches)
        self.to_play = np.zeros(self.rows, np.int8)
        self.end = np.zeros(self.rows, np.int64)       # row of the segment's final observation
        self.terminated = np.zeros(self.rows, bool)    # the segment's episode terminated at `end`
        self.ids = np.full(self.rows, -1, np.int64)    # position id of each row (-1: never written)
        self.priority = np.zeros(self.rows, np.float64)  # of each sampleable position stored (0 elsewhere)
        self.tree = SumTree(self.rows)                 # priority^alpha (1 when uniform) of sampleable positions
        self.max_tree = MaxTree(self.rows)             # priority, for the priority of new positions
        self.segments: deque[tuple[int, int, int]] = deque()  # (first row, rows, sampleable positions)
        self.head = 0
        self.lap = 0
        self.num_positions = 0
        self.inserted_positions = 0
        self.evicted_positions = 0

    @property
    def max_priority(self) -> float:
        """Returns the largest priority stored now (1 in an empty replay): what new positions get."""
        return self.max_tree.total if self.num_positions else 1.0

    def insert(self, segment: Segment) -> int:
        """Stores a validated segment; returns the number of sampleable positions it added."""
        n_rows = segment.num_steps + 1
        if n_rows > self.rows:
            raise ValueError(f"a segment of {segment.num_steps} steps does not fit a replay of {self.rows} rows")
        if self.head + n_rows > self.rows:
            self._evict_rows(self.head, self.rows)
            self.head, self.lap = 0, self.lap + 1
        self._evict_rows(self.head, self.head + n_rows)
        while self.segments and self.num_positions + segment.num_positions > self.capacity:
            self._evict_oldest()
        new_priority = self.max_priority  # the largest of what is stored once the evicted segments are gone
        first, steps = self.head, segment.num_steps
        rows = slice(first, first + n_rows)
        self.obs[rows] = segment.obs
        self.actions[first:first + steps] = segment.actions
        # o_T has no action; past the end the targets draw random ones
        self.actions[first + steps] = segment.actions[-1]
        self.rewards[rows] = np.append(segment.rewards, 0.0)
        self.values[rows] = segment.root_values
        self.policies[first:first + steps] = segment.policies
        self.policies[first + steps] = 0.0
        if self.spec.num_sampled:
            self.sampled[first:first + steps] = segment.sampled_actions
            self.sampled[first + steps] = segment.sampled_actions[-1]
        if self.spec.env.num_chance_outcomes:
            self.chances[rows] = np.append(segment.chance_outcomes, 0)
        self.legal[first:first + steps] = segment.legal_masks
        self.legal[first + steps] = True
        self.to_play[rows] = segment.to_play
        self.end[rows] = first + steps
        self.terminated[rows] = segment.terminated
        self.ids[rows] = self.lap * self.rows + np.arange(first, first + n_rows)
        positions = np.arange(first, first + segment.num_positions)
        self.priority[rows] = 0.0
        self.priority[positions] = new_priority
        self.max_tree.set(np.arange(first, first + n_rows), self.priority[rows])
        leaves = np.zeros(n_rows)
        leaves[: segment.num_positions] = new_priority ** self.alpha if self.prioritized else 1.0
        self.tree.set(np.arange(first, first + n_rows), leaves)
        self.segments.append((first, n_rows, segment.num_positions))
        self.head += n_rows
        self.num_positions += segment.num_positions
        self.inserted_positions += segment.num_positions
        return segment.num_positions

    def _evict_oldest(self) -> None:
        first, n_rows, positions = self.segments.popleft()
        rows = np.arange(first, first + n_rows)
        self.tree.set(rows, np.zeros(n_rows))
        self.priority[rows] = 0.0
        self.max_tree.set(rows, np.zeros(n_rows))
        self.ids[first:first + n_rows] = -1
        self.num_positions -= positions
        self.evicted_positions += positions

    def _evict_rows(self, start: int, stop: int) -> None:
        while self.segments and self.segments[0][0] < stop and self.segments[0][0] + self.segments[0][1] > start:
            self._evict_oldest()

    def sample(self, batch_size: int, batch_id: int, sender: str, beta: float = 1.0, extras=()) -> Batch:
        """Returns a batch of positions drawn in proportion to priority^alpha, with their targets and the
        `extras` (of BATCH_EXTRAS) asked for."""
        if self.num_positions == 0:
            raise ValueError("the replay is empty")
        total = self.tree.total
        mass = (np.arange(batch_size) + self.rng.random(batch_size)) * (total / batch_size)  # stratified
        rows = self.tree.find(np.minimum(mass, np.nextafter(total, 0)))
        if self.prioritized:
            probs = self.tree.values(rows) / total
            weights = (self.num_positions * probs) ** (-beta)
            weights = (weights / weights.max()).astype(np.float32)
        else:
            weights = np.ones(batch_size, np.float32)
        return self.targets(rows, batch_id, sender, weights, extras=extras)

    def update_priorities(self, ids: np.ndarray, priorities: np.ndarray) -> tuple[int, int]:
        """Sets the priorities of positions still stored; returns (applied, ignored as evicted)."""
        if not self.prioritized:
            return 0, len(ids)
        rows = ids % self.rows
        live = (ids >= 0) & (self.ids[rows] == ids) & (self.tree.values(rows) > 0)
        if live.any():
            values = np.maximum(priorities[live], 0.0) + PRIORITY_EPS
            self.tree.set(rows[live], values ** self.alpha)
            self.priority[rows[live]] = values
            self.max_tree.set(rows[live], values)
        return int(live.sum()), int((~live).sum())

    def _trajectory(self, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Returns, for positions at rows `start` [B], the rows of o_t .. o_{t+K+n} held at their segment's
        final observation [B, K+n+1] and the steps from t to that observation [B]: what the target maths
        of `zenzero.replay.targets` read the ring through."""
        end = self.end[start]
        rows = np.minimum(start[:, None] + np.arange(self.unroll_steps + self.td_steps + 1), end[:, None])
        return rows, end - start

    def value_parts(self, start: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns the n-step value targets of positions at rows `start` [B] and their K unroll steps as
        parts: (partial [B, K+1]: the discounted rewards inside the window, seen from the player to move;
        discount [B, K+1]: the signed discount of the bootstrap value, 0 where there is none; boot [B, K+1]:
        the row whose value closes the window). The target is partial + discount * value[boot]."""
        rows, length = self._trajectory(start)
        horizon = self.td_horizons(rows[:, :self.unroll_steps + 1])
        parts = target_maths.value_parts(self.rewards[rows[:, :-1]], self.to_play[rows], length, horizon,
                                         self.terminated[start], discount=self.discount)
        return parts.partial, parts.bootstrap_discount, start[:, None] + parts.bootstrap_step

    def intrinsic_parts(self, start: np.ndarray) -> dict[str, np.ndarray]:
        """Returns what a learner needs to add rewards of its own to the targets of positions at rows `start`
        [B] (the fields of `Batch` under NEXT_OBS): the observations after the M = K + n actions from t on,
        whether each was taken in the episode, and the coefficients of the reward and value targets in the
        rewards of those actions (the same discounts, horizons, signs and value-prefix sums as the targets')."""
        rows, length = self._trajectory(start)
        horizon = self.td_horizons(rows[:, :self.unroll_steps + 1])
        parts = target_maths.intrinsic_parts(self.to_play[rows], length, horizon, discount=self.discount,
                                             value_prefix_horizon=self.value_prefix_horizon)
        return {"next_obs": self.obs[rows[:, 1:]], "next_weights": parts.next_weights,
                "reward_coefficients": parts.reward_coefficients, "value_coefficients": parts.value_coefficients}

    def td_horizons(self, rows: np.ndarray) -> np.ndarray:
        """Returns the TD horizon of the positions at `rows` (`targets.td_horizons`), their age being the
        replay rows written since."""
        age = (self.lap * self.rows + self.head) - self.ids[rows]
        return target_maths.td_horizons(age, td_steps=self.td_steps, off_policy_age=self.off_policy_age)

    def targets(self, start: np.ndarray, batch_id: int, sender: str, weights: np.ndarray | None = None,
                extras=()) -> Batch:
        """Returns the training targets of positions at rows `start` [B] (see `Batch`), with `extras`."""
        k_steps, batch = self.unroll_steps, len(start)
        rows, length = self._trajectory(start)
        safe = rows[:, :k_steps + 1]                                 # [B, K+1]: rows of the unroll's positions
        inside = np.arange(k_steps + 1) < length[:, None]            # [B, K+1]: an action was taken there
        terminated = self.terminated[start][:, None]                 # [B, 1]
        acted = inside[:, :k_steps]                                  # [B, K]
        random = self.spec.action.random(self.rng, (batch, k_steps))
        mask = acted.reshape(*acted.shape, *(1,) * len(self.spec.action.shape))
        actions = np.where(mask, self.actions[safe[:, :k_steps]], random)
        partial, discount, boot = self.value_parts(start)
        fields = {}
        if self.spec.num_sampled:
            fields["sampled_actions"] = self.sampled[np.minimum(safe, self.end[start][:, None] - 1)]
        if self.spec.env.num_chance_outcomes:
            fields["chance_outcomes"] = np.where(acted, self.chances[safe[:, :k_steps]], 0).astype(np.int64)
        if UNROLL_OBS in extras:
            fields["unroll_obs"] = self.obs[safe[:, 1:]]
        if BOOTSTRAPS in extras:
            fields.update(bootstrap_obs=self.obs[boot], value_partials=partial.astype(np.float32),
                          bootstrap_discounts=discount.astype(np.float32))
        if NEXT_OBS in extras:
            fields.update(self.intrinsic_parts(start))
        return Batch(
            sender=sender, batch_id=batch_id,
            obs=self.obs[start],
            actions=actions.astype(self.spec.action.dtype),
            target_rewards=target_maths.reward_targets(np.where(acted, self.rewards[safe[:, :k_steps]], 0.0),
                                                       value_prefix_horizon=self.value_prefix_horizon
                                                       ).astype(np.float32),
            reward_weights=(acted | terminated).astype(np.float32),
            target_policies=(self.policies[safe] * inside[..., None]).astype(np.float32),
            policy_weights=inside.astype(np.float32),
            target_values=(partial + discount * self.values[boot]).astype(np.float32),
            value_weights=(inside | terminated).astype(np.float32),
            to_play=self.to_play[safe],
            positions=self.ids[start],
            importance_weights=np.ones(batch, np.float32) if weights is None else weights,
            **fields,
        )

    # persistence

    def state(self) -> dict:
        """Returns everything needed to rebuild this replay (arrays and counters)."""
        used = slice(0, max((f + n for f, n, _ in self.segments), default=0))
        return {
            **{name: getattr(self, name)[used] for name in _ROW_FIELDS},
            "leaves": self.tree.values(np.arange(used.stop)) if used.stop else np.zeros(0),
            "segments": np.array(list(self.segments), np.int64).reshape(-1, 3),
            "head": self.head, "lap": self.lap, "num_positions": self.num_positions,
            "inserted_positions": self.inserted_positions, "evicted_positions": self.evicted_positions,
            "rows": self.rows,
        }

    def load_snapshot(self, snapshot: dict) -> None:
        """Restores the replay from an arranger snapshot as `read_snapshot` returns it (its arrays, and its
        non-array state under meta["replay"]); raises ValueError as `load_state` does."""
        arrays = {name: value for name, value in snapshot.items() if name != "meta"}
        self.load_state({**arrays, **snapshot["meta"]["replay"]})

    def load_state(self, state: dict) -> None:
        """Restores a `state()`; raises ValueError if it does not fit this replay's shapes."""
        missing = [name for name in _ROW_FIELDS if name not in state]
        if missing:
            raise ValueError(f"the checkpoint's replay lacks {', '.join(missing)} (written by another version?)")
        for name in _ROW_FIELDS:
            mine, theirs = getattr(self, name), state[name]
            if theirs.shape[1:] != mine.shape[1:] or theirs.dtype != mine.dtype or state["rows"] != self.rows:
                raise ValueError(f"the checkpoint's replay ({state['rows']} rows, {name} {theirs.shape[1:]} "
                                 f"{theirs.dtype}) does not fit this config ({self.rows} rows, {name} "
                                 f"{mine.shape[1:]} {mine.dtype})")
        used = len(state["ids"])
        for name in _ROW_FIELDS:
            if getattr(self, name).shape[0]:  # sampled actions and chances are kept only where they exist
                getattr(self, name)[:used] = state[name]
        if used:
            self.tree.set(np.arange(used), state["leaves"])
            self.max_tree.set(np.arange(used), state["priority"])
        self.segments = deque(tuple(int(x) for x in row) for row in state["segments"])
        for name in ("head", "lap", "num_positions", "inserted_positions", "evicted_positions"):
            setattr(self, name, int(state[name]))
