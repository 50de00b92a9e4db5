"""The env-stepping loop, written once: N environments stepped together, for the collectors (an episode
that ends starts the next at once) and for evaluation (each env plays one episode, then waits)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs.adapters import Env, EnvError, TimeStep, make_env
from zenzero.envs.spec import EnvSpec
from zenzero.games import Game


@dataclass(frozen=True)
class Observations:
    """What the agent acts on for N environments.

    obs      [N, *obs_shape] of the spec's dtype
    legal    [N, L] bool (L: the number of discrete actions, 0 for other action spaces)
    to_play  [N] int8: the player to move (ONE_PLAYER in one-player environments)
    games    the N simulator states for AlphaZero search, or None where the envs have none
    """

    obs: np.ndarray
    legal: np.ndarray
    to_play: np.ndarray
    games: list[Game] | None = None

    def __len__(self) -> int:
        return len(self.obs)

    def select(self, rows: np.ndarray) -> "Observations":
        """Returns the observations at `rows` [M]."""
        games = None if self.games is None else [self.games[i] for i in rows]
        return Observations(self.obs[rows], self.legal[rows], self.to_play[rows], games)


@dataclass(frozen=True)
class StepResult:
    """The outcome of one step of the environments at `rows`.

    rows        [M] int64: the envs that were stepped
    final       what each action led to (before any reset): observations, legal masks, player to move
    rewards     [M] float32: the reward of the player who acted
    terminated  [M] bool; truncated: [M] bool
    chance      [M] int64: the outcome of chance after each action (-1 where the env exposes none)
    returns     returns of the episodes that ended, in the order of `rows`
    """

    rows: np.ndarray
    final: Observations
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    chance: np.ndarray
    returns: list[float]


def _observations(steps: list[TimeStep], games: list[Game] | None = None) -> Observations:
    return Observations(obs=np.stack([s.obs for s in steps]), legal=np.stack([s.legal for s in steps]),
                        to_play=np.array([s.to_play for s in steps], np.int8), games=games)


class EnvBatch:
    """N environments stepped together.

    With `auto_reset` (collectors) an env whose episode ends is reset at once and goes on; without it
    (evaluation) it stays done, and `active` lists the envs whose episode still runs.
    """

    def __init__(self, envs: list[Env], seeds: list[int], *, auto_reset: bool = True):
        if not envs:
            raise ValueError("an EnvBatch needs at least one environment")
        self.envs = envs
        self.spec: EnvSpec = envs[0].spec
        self.auto_reset = auto_reset
        self.returns = np.zeros(len(envs))           # of the episode under way (the last one when done)
        self.done = np.zeros(len(envs), bool)
        self._last = [env.reset(seed=seed) for env, seed in zip(envs, seeds)]

    @classmethod
    def make(cls, config: EnvConfig, num_envs: int, seed: int, *, auto_reset: bool = True) -> "EnvBatch":
        """Returns `num_envs` new environments of the config, seeded seed, seed + 1, ..."""
        return cls([make_env(config) for _ in range(num_envs)], [seed + i for i in range(num_envs)],
                   auto_reset=auto_reset)

    def __len__(self) -> int:
        return len(self.envs)

    @property
    def active(self) -> np.ndarray:
        """Returns the rows [M] of the envs whose episode runs (every row with auto_reset)."""
        return np.flatnonzero(~self.done)

    def observe(self, rows: np.ndarray | None = None) -> Observations:
        """Returns the current observations of the envs at `rows` (default: all)."""
        rows = np.arange(len(self.envs)) if rows is None else rows
        games = [self.envs[i].game() for i in rows]
        return _observations([self._last[i] for i in rows], None if any(g is None for g in games) else games)

    def step(self, actions: np.ndarray, rows: np.ndarray | None = None) -> StepResult:
        """Steps the envs at `rows` (default: all) with `actions` [M, *action_shape]."""
        rows = np.arange(len(self.envs)) if rows is None else np.asarray(rows, np.int64)
        if len(actions) != len(rows):
            raise ValueError(f"actions: {len(actions)} for {len(rows)} environments")
        if self.done[rows].any():
            raise EnvError(f"rows {rows[self.done[rows]].tolist()}: their episode has ended (auto_reset is off)")
        results: list[TimeStep] = []
        returns = []
        for i, action in zip(rows, actions):
            step = self.envs[i].step(action)
            results.append(step)
            self.returns[i] += step.reward
            if step.terminated or step.truncated:
                returns.append(float(self.returns[i]))
                if self.auto_reset:
                    self.returns[i] = 0.0
                    self._last[i] = self.envs[i].reset()
                    continue
                self.done[i] = True
            self._last[i] = step
        return StepResult(rows=rows, final=_observations(results),
                          rewards=np.array([s.reward for s in results], np.float32),
                          terminated=np.array([s.terminated for s in results], bool),
                          truncated=np.array([s.truncated for s in results], bool),
                          chance=np.array([s.chance for s in results], np.int64), returns=returns)

    def close(self) -> None:
        for env in self.envs:
            env.close()
