"""The env-stepping loop, written once: N environments stepped together, for the collectors (an episode
that ends starts the next at once) and for evaluation (each env plays one episode, then waits); one row
per agent where an env has many (`zenzero.envs.multiagent`)."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs.base import EnvError, TimeStep
from zenzero.envs.factory import make_env
from zenzero.envs.multiagent import as_multi_agent
from zenzero.games import Game
from zenzero.specs import EnvSpec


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
    """The outcome of one step at `rows`.

    rows        [M] int64: the rows (agents) that acted
    final       what each action led to (before any reset): observations, legal masks, player to move
    rewards     [M] float32: the reward of the agent (or player) who acted
    terminated  [M] bool; truncated: [M] bool: the row's episode ended (for many agents: the agent left)
    chance      [M] int64: the outcome of chance after each action (-1 where the env exposes none)
    returns     returns of the rows' episodes that ended, in the order of `rows`
    env_steps   the number of environments stepped
    broken      [M] bool: the row's env failed at this step (raised, returned NaN, or timed out): its episode
                is abandoned (the env was reset), and nothing else of the row's entry is meaningful
    """

    rows: np.ndarray
    final: Observations
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    chance: np.ndarray
    returns: list[float]
    env_steps: int = 0
    broken: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))


def _observations(steps: list[TimeStep], games: list[Game] | None = None) -> Observations:
    return Observations(obs=np.stack([s.obs for s in steps]), legal=np.stack([s.legal for s in steps]),
                        to_play=np.array([s.to_play for s in steps], np.int8), games=games)


class EnvTimeout(EnvError):
    """An environment's step took longer than its time limit."""


@contextmanager
def _time_limit(seconds: float):
    """Raises EnvTimeout in the block after `seconds` (0: no limit). SIGALRM interrupts Python code only, and
    only in the main thread; elsewhere there is no limit."""
    if seconds <= 0 or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(_signum, _frame):
        raise EnvTimeout(f"a step took longer than {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class EnvBatch:
    """N environments stepped together, one row per agent slot (`zenzero.envs.multiagent`: one slot for
    a one-agent env, so that rows are envs): row r is slot r % S of env r // S.

    A row is *live* while its agent takes part in its env's episode; `active` lists the live rows, the ones
    to act for. A step takes actions for rows, and for every env it touches an action for each of its live
    rows. With `auto_reset` (collectors) an env whose episode ends is reset at once and goes on; without it
    (evaluation) its rows stay out of `active`. `returns[r]` is the return of row r's agent in its current (or last)
    episode; `appeared[r]` whether an agent took part in row r in that episode of its env.

    With `remake` (collectors) an env that fails at a step (its code raises, it returns NaN, or the step
    outlasts `step_timeout_s`) does not end the batch: its rows come back `broken`, the failure is listed in
    `failures`, and the env is reset (or, if that fails too, made anew with `remake`).
    """

    def __init__(self, envs: list, seeds: list[int], *, auto_reset: bool = True,
                 remake: Callable[[], object] | None = None, step_timeout_s: float = 0.0):
        if not envs:
            raise ValueError("an EnvBatch needs at least one environment")
        self.envs = envs
        self.worlds = [as_multi_agent(env) for env in envs]
        self.spec: EnvSpec = self.worlds[0].spec
        self.agent_names: tuple[str, ...] = self.worlds[0].agent_names
        self.slots = len(self.agent_names)
        if any(w.agent_names != self.agent_names for w in self.worlds):
            raise ValueError("the environments of an EnvBatch need the same agents")
        self.auto_reset = auto_reset
        self.remake = remake
        self.step_timeout_s = step_timeout_s
        self.failures: list[str] = []  # what failed since the caller last emptied it
        self.failed = 0
        rows = len(envs) * self.slots
        self.returns = np.zeros(rows)
        self.live = np.zeros(rows, bool)
        self.appeared = np.zeros(rows, bool)
        self._last: list[TimeStep | None] = [None] * rows
        for i, (world, seed) in enumerate(zip(self.worlds, seeds)):
            self._start(i, world.reset(seed=seed))

    @classmethod
    def make(cls, config: EnvConfig, num_envs: int, seed: int, *, auto_reset: bool = True,
             step_timeout_s: float = 0.0) -> "EnvBatch":
        """Returns `num_envs` new environments of the config, seeded seed, seed + 1, ...; with `auto_reset`, an
        env that fails is reset or made again (see the class)."""
        return cls([make_env(config) for _ in range(num_envs)], [seed + i for i in range(num_envs)],
                   auto_reset=auto_reset, remake=(lambda: make_env(config)) if auto_reset else None,
                   step_timeout_s=step_timeout_s)

    def __len__(self) -> int:
        """Returns the number of rows (environments times agent slots)."""
        return len(self._last)

    def _start(self, env: int, first: dict[int, TimeStep]) -> None:
        """Begins env's episode with the first time steps of its agents."""
        if not first:
            raise EnvError(f"environment {env}: its reset left no agent")
        rows = slice(env * self.slots, (env + 1) * self.slots)
        self.returns[rows], self.live[rows], self.appeared[rows] = 0.0, False, False
        for slot, step in first.items():
            self._join(env * self.slots + slot, step)

    def _join(self, row: int, step: TimeStep) -> None:
        self._last[row], self.live[row], self.appeared[row], self.returns[row] = step, True, True, 0.0

    @property
    def active(self) -> np.ndarray:
        """Returns the rows [M] whose agents are to act (live: an ended episode leaves none)."""
        return np.flatnonzero(self.live)

    def observe(self, rows: np.ndarray | None = None) -> Observations:
        """Returns the current observations of the rows (default: `active`)."""
        rows = self.active if rows is None else rows
        games = [self.worlds[i // self.slots].game() for i in rows]
        return _observations([self._last[i] for i in rows], None if any(g is None for g in games) else games)

    def step(self, actions: np.ndarray, rows: np.ndarray | None = None) -> StepResult:
        """Steps the rows (default: `active`) with `actions` [M, *action_shape]: each env they belong to once,
        with the actions of all its live agents."""
        rows = self.active if rows is None else np.asarray(rows, np.int64)
        if len(actions) != len(rows):
            raise ValueError(f"actions: {len(actions)} for {len(rows)} rows")
        idle = ~self.live[rows]
        if idle.any():
            raise EnvError(f"rows {rows[idle].tolist()}: no agent acts there (its episode has ended"
                           + (", or it left)" if self.slots > 1 else " and auto_reset is off)"))
        envs = rows // self.slots
        results: dict[int, TimeStep] = {}
        returns = []
        stepped = list(dict.fromkeys(envs.tolist()))  # in the order of rows
        for env in stepped:
            at = np.flatnonzero(envs == env)
            base = env * self.slots
            if len(at) != int(self.live[base:base + self.slots].sum()):
                raise EnvError(f"environment {env}: a step needs an action for each of its live rows "
                               f"{(np.flatnonzero(self.live[base:base + self.slots]) + base).tolist()}, got "
                               f"{rows[at].tolist()}")
            try:
                with _time_limit(self.step_timeout_s):
                    out = self.worlds[env].step({int(rows[k]) - base: actions[k] for k in at})
            except Exception as exc:  # the env's own code, its outputs (EnvError), or its time limit
                if self.remake is None:
                    raise
                self._recover(env, f"{type(exc).__name__}: {exc}")
                continue
            for slot, step in out.acted.items():
                row = base + slot
                results[row] = self._last[row] = step
                self.returns[row] += step.reward
                if step.terminated or step.truncated:
                    self.live[row] = False
                    returns.append(float(self.returns[row]))
            for slot, step in out.joined.items():
                self._join(base + slot, step)
            if self.auto_reset and not self.live[base:base + self.slots].any():  # the env's episode is over
                self._start(env, self.worlds[env].reset())
        broken = np.array([int(r) not in results for r in rows], bool)
        failed_envs = len(set((rows[broken] // self.slots).tolist()))
        # a broken row's entries: its new episode's first step with nothing done (the builder drops the row)
        steps = [results.get(int(r)) or self._last[int(r)] or self._any_last() for r in rows]
        return StepResult(rows=rows, final=_observations(steps),
                          rewards=np.array([0.0 if b else s.reward for s, b in zip(steps, broken)], np.float32),
                          terminated=np.array([s.terminated and not b for s, b in zip(steps, broken)], bool),
                          truncated=np.array([s.truncated and not b for s, b in zip(steps, broken)], bool),
                          chance=np.array([-1 if b else s.chance for s, b in zip(steps, broken)], np.int64),
                          returns=returns, env_steps=len(stepped) - failed_envs, broken=broken)

    def _any_last(self) -> TimeStep:
        return next(s for s in self._last if s is not None)

    def _recover(self, env: int, reason: str) -> None:
        """Abandons env's episode after a failure: resets it, or makes it anew if the reset fails too."""
        self.failed += 1
        try:
            with _time_limit(self.step_timeout_s):
                first = self.worlds[env].reset()
            how = "reset"
        except Exception:
            self.envs[env] = self.remake()
            self.worlds[env] = as_multi_agent(self.envs[env])
            first = self.worlds[env].reset()
            how = "made again"
        self.failures.append(f"environment {env} failed ({reason}); its episode is dropped and the env {how}")
        self._start(env, first)

    def episode_returns(self) -> np.ndarray:
        """Returns the returns [N, S] of each env's current (or last) episode per agent slot, NaN for the
        slots where no agent took part."""
        shape = (len(self.envs), self.slots)
        return np.where(self.appeared, self.returns, np.nan).reshape(shape)

    def close(self) -> None:
        for world in self.worlds:
            world.close()
