"""Toy tasks for the learning tier (`tests/test_learning_tier.py`): each learnt in seconds, and made so that
the part of its algorithm family that the tier checks is what solves it. Each shows a cue that the right
action depends on, so that no fixed action, and no untrained network (which plays one action whatever it
sees), passes the tier's goal.

    DelayedCue   MuZero (pUCT), Gumbel MuZero, EfficientZero: a door chosen at the start pays only steps
                 later (EfficientZero's doors: rewards over several steps, on both sides of its value
                 prefix's resets)
    BiasedCoin   Stochastic MuZero: a bet on a coin whose bias the cue tells; the coin is a chance outcome
    PointAt      Sampled MuZero with a Gaussian policy: a continuous action rewarded near a target
The game for AlphaZero is `zenzero.games.nim.Nim` (env.id `nim`): AlphaZero plans with a game's rules, which
only games of `zenzero.games.GAMES` give it.
"""

from __future__ import annotations

import numpy as np

from zenzero.envs.base import TimeStep
from zenzero.specs import ONE_PLAYER, ActionSpec, EnvSpec


class _Toy:
    """What the toys share: a spec, an rng reseeded by `reset(seed)`, no simulator, no rendering."""

    def __init__(self, spec: EnvSpec):
        self.spec = spec
        self.rng = np.random.default_rng()

    def _seed(self, seed: int | None) -> None:
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def game(self):
        return None

    def render(self):
        return None

    def close(self) -> None:
        pass


class DelayedCue(_Toy):
    """Implements `zenzero.envs.base.Env`: a cue c, uniform in [0, doors), is shown at the start, and the
    first action opens a door; then action 0 (wait) is the only legal one until the episode ends, after
    len(right) steps. Door c pays `right[t]` at step t + 1, any other door `wrong[t]`. By default the right
    door pays 1 at the last step and the others nothing: the reward comes steps after the choice that earns
    it, so only values carried back through the dynamics (or n-step targets) find it. An agent that opens
    one door whatever the cue returns (sum(right) + (doors - 1) sum(wrong)) / doors on average; random
    play the same.

    Observations [2 * doors + 1] float32: the cue one-hot, the door opened one-hot (zeros before), the
    fraction of the episode played."""

    def __init__(self, doors: int = 4, right: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0),
                 wrong: tuple[float, ...] | None = None):
        wrong = (0.0,) * len(right) if wrong is None else wrong
        if len(wrong) != len(right) or not right:
            raise ValueError(f"right and wrong: expected one reward per step, as many of each, got {right} and {wrong}")
        super().__init__(EnvSpec.discrete((2 * doors + 1,), doors))
        self.doors, self.right, self.wrong = doors, tuple(map(float, right)), tuple(map(float, wrong))
        self.cue, self.door, self.t = 0, -1, 0
        self._choose = np.ones(doors, bool)
        self._wait = np.arange(doors) == 0

    def _timestep(self, reward: float = 0.0, terminated: bool = False) -> TimeStep:
        obs = np.zeros(self.spec.obs_shape, np.float32)
        obs[self.cue] = 1.0
        if self.door >= 0:
            obs[self.doors + self.door] = 1.0
        obs[-1] = self.t / len(self.right)
        return TimeStep(obs, self._choose if self.t == 0 else self._wait, ONE_PLAYER, reward, terminated)

    def reset(self, seed: int | None = None) -> TimeStep:
        self._seed(seed)
        self.cue, self.door, self.t = int(self.rng.integers(self.doors)), -1, 0
        return self._timestep()

    def step(self, action) -> TimeStep:
        if self.t == 0:
            self.door = int(action)
        rewards = self.right if self.door == self.cue else self.wrong
        self.t += 1
        return self._timestep(rewards[self.t - 1], terminated=self.t == len(self.right))


class BiasedCoin(_Toy):
    """Implements `zenzero.envs.base.Env` with chance outcomes: one step a game. The cue c, uniform in
    [0, len(heads)), says how likely heads are, heads[c]; the agent then keeps out (action 0, reward 0) or
    bets (action 1: +1 on heads, -1 on tails), and the coin falls either way (the step's chance outcome: 1
    heads, 0 tails). Betting is right where heads[c] > 1/2, and worth 2 heads[c] - 1; only a model that
    weighs each outcome's reward by its chance there finds it. Keeping out always returns 0, and so does
    betting always where the cues' chances of heads average 1/2 (as the default's do).

    Observations [len(heads)] float32: the cue one-hot (zeros once the game is over)."""

    def __init__(self, heads: tuple[float, ...] = (0.9, 0.1, 0.8, 0.2)):
        super().__init__(EnvSpec((len(heads),), ActionSpec("discrete", (), 2), num_chance_outcomes=2))
        self.heads = tuple(float(p) for p in heads)
        self.cue, self.done = 0, False
        self._legal = np.ones(2, bool)

    def _obs(self) -> np.ndarray:
        obs = np.zeros(self.spec.obs_shape, np.float32)
        if not self.done:
            obs[self.cue] = 1.0
        return obs

    def reset(self, seed: int | None = None) -> TimeStep:
        self._seed(seed)
        self.cue, self.done = int(self.rng.integers(len(self.heads))), False
        return TimeStep(self._obs(), self._legal)

    def step(self, action) -> TimeStep:
        heads = bool(self.rng.random() < self.heads[self.cue])
        reward = (1.0 if heads else -1.0) if int(action) == 1 else 0.0
        self.done = True
        return TimeStep(self._obs(), self._legal, ONE_PLAYER, reward, terminated=True, chance=int(heads))


class PointAt(_Toy):
    """Implements `zenzero.envs.base.Env` with one continuous action in [-1, 1]: one step a game. The
    target x, uniform in [-spread, spread], is the observation; the action a earns 1 - |a - x|. A fixed
    action scores at most 1 - spread / 2 on average; only a policy that puts its samples within a few
    hundredths of x scores close to 1."""

    def __init__(self, spread: float = 0.75):
        super().__init__(EnvSpec((1,), ActionSpec("continuous", (1,), 0, (-1.0,), (1.0,))))
        self.spread = float(spread)
        self.target, self.done = 0.0, False
        self._legal = np.ones(0, bool)

    def _obs(self) -> np.ndarray:
        return np.array([0.0 if self.done else self.target], np.float32)

    def reset(self, seed: int | None = None) -> TimeStep:
        self._seed(seed)
        self.target, self.done = float(self.rng.uniform(-self.spread, self.spread)), False
        return TimeStep(self._obs(), self._legal)

    def step(self, action) -> TimeStep:
        a = float(np.clip(np.asarray(action, np.float64).reshape(-1)[0], -1.0, 1.0))
        self.done = True
        return TimeStep(self._obs(), self._legal, ONE_PLAYER, 1.0 - abs(a - self.target), terminated=True)
