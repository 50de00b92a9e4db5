"""Fakes of the role interfaces, small enough for a whole run in seconds: an environment, a network, and a
builder of valid segments. Configs name them like any env or network of your own:

    env.id: zenzero.testing.fakes:FakeEnv
    algorithm.network: zenzero.testing.fakes:FakeNetwork
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from zenzero.bus.messages import Segment
from zenzero.config import AlgorithmConfig
from zenzero.envs.base import TimeStep
from zenzero.models.protocol import NetworkOutput, RootOutput
from zenzero.specs import ONE_PLAYER, DataSpec, EnvSpec


class UniformModel:
    """A `Model` for rule-based search that knows nothing: uniform priors over `num_actions`, values 0 (the
    game's rules must find the win)."""

    version = learner_step = 0

    def __init__(self, num_actions: int = 9):
        self.num_actions = num_actions

    def initial(self, obs):
        n = len(obs)
        return RootOutput(np.zeros((n, 1), np.float32), np.zeros((n, self.num_actions), np.float32),
                          np.zeros(n, np.float32))


class FakeEnv:
    """Implements `zenzero.envs.base.Env`: a corridor of `length` cells; action 1 steps right (reward 1
    when it reaches the end, which terminates), action 0 stays, action 2 is illegal at the start. Episodes
    are truncated after `limit` steps. Observations [2] float32: the position and the step, scaled to [0, 1]."""

    def __init__(self, length: int = 4, limit: int = 12):
        self.length, self.limit = length, limit
        self.spec = EnvSpec.discrete((2,), 3)
        self.position = self.steps = 0

    def _timestep(self, reward=0.0, terminated=False, truncated=False) -> TimeStep:
        obs = np.array([self.position / self.length, self.steps / self.limit], np.float32)
        legal = np.array([True, True, self.position > 0])
        return TimeStep(obs, legal, ONE_PLAYER, reward, terminated, truncated)

    def reset(self, seed=None) -> TimeStep:
        self.position = self.steps = 0
        return self._timestep()

    def step(self, action) -> TimeStep:
        action = int(action)
        if action == 2 and self.position == 0:
            raise ValueError("FakeEnv: action 2 is illegal at the start")
        self.steps += 1
        self.position = max(0, self.position + (1 if action == 1 else -1 if action == 2 else 0))
        done = self.position >= self.length
        return self._timestep(1.0 if done else 0.0, terminated=done, truncated=not done and self.steps >= self.limit)

    def game(self):
        return None

    def render(self):
        return None

    def close(self) -> None:
        pass


class Arrivals:
    """A PettingZoo parallel environment (duck-typed: no pettingzoo import) whose agents come and go on a fixed
    schedule, for `zenzero.envs.multiagent`. Agents scout_0 and scout_1 start; guard_0 joins at step
    `join_at`; scout_0 terminates at step 3; guard_0 leaves at step 4 without a flag; scout_1 is truncated at
    step `limit`, which ends the episode. Every agent has actions 0, 1, 2 and is rewarded action * (slot + 1)
    (its slot: its index in possible_agents); scouts observe [slot, step], the guard [slot, step, 1]."""

    metadata = {"name": "arrivals"}

    def __init__(self, join_at: int = 2, limit: int = 5, nan_at: int = -1):
        import gymnasium as gym

        self.join_at, self.limit, self.nan_at = join_at, limit, nan_at
        self.possible_agents = ["scout_0", "scout_1", "guard_0"]
        self._spaces = {n: gym.spaces.Box(-np.inf, np.inf, (3 if n == "guard_0" else 2,), np.float32)
                        for n in self.possible_agents}
        self._actions = gym.spaces.Discrete(3)
        self.agents: list[str] = []
        self.t = 0

    def observation_space(self, agent):
        return self._spaces[agent]

    def action_space(self, agent):
        return self._actions

    def _obs(self, agent):
        slot = self.possible_agents.index(agent)
        values = [slot, self.t] + ([1.0] if agent == "guard_0" else [])
        return np.array(values, np.float32) * (np.nan if self.t == self.nan_at else 1.0)

    def reset(self, seed=None, options=None):
        self.t = 0
        self.agents = ["scout_0", "scout_1"]
        return {a: self._obs(a) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        missing = set(self.agents) - set(actions)
        if missing:
            raise KeyError(f"no action for {sorted(missing)}")
        self.t += 1
        acting = list(self.agents)
        rewards = {a: float(actions[a]) * (self.possible_agents.index(a) + 1) for a in acting}
        terminations = {a: a == "scout_0" and self.t == 3 for a in acting}
        truncations = {a: a == "scout_1" and self.t >= self.limit for a in acting}
        left = {a for a in acting if terminations[a] or truncations[a] or (a == "guard_0" and self.t == 4)}
        self.agents = [a for a in acting if a not in left] + (["guard_0"] if self.t == self.join_at else [])
        observations = {a: self._obs(a) for a in set(acting) | set(self.agents)}
        return observations, rewards, terminations, truncations, {a: {} for a in observations}

    def render(self):
        return None

    def close(self):
        pass


class FakeNetwork(nn.Module):
    """Implements `zenzero.models.protocol.Network` with one linear layer per function (discrete actions)."""

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig, needs: frozenset[str] = frozenset()):
        super().__init__()
        self.num_actions = spec.num_actions
        self.value_support, self.reward_support = algo.value_support_size, algo.reward_support_size
        size = int(np.prod(spec.obs_shape))
        self.represent = nn.Linear(size, 8)
        self.dynamics = nn.Linear(8 + self.num_actions, 8)
        self.policy = nn.Linear(8, self.num_actions)
        self.value = nn.Linear(8, 2 * self.value_support + 1)
        self.reward = nn.Linear(8, 2 * self.reward_support + 1)

    def initial(self, obs: torch.Tensor) -> NetworkOutput:
        latent = torch.tanh(self.represent(obs.float().flatten(1)))
        return NetworkOutput(latent, self.policy(latent), self.value(latent))

    def recurrent(self, latent: torch.Tensor, action: torch.Tensor) -> NetworkOutput:
        onehot = nn.functional.one_hot(action, self.num_actions).float()
        latent = torch.tanh(self.dynamics(torch.cat([latent, onehot], dim=-1)))
        return NetworkOutput(latent, self.policy(latent), self.value(latent), self.reward(latent))


def segment(spec: DataSpec, steps: int, *, seq: int = 0, collector: str = "c", incarnation: int = 0,
            positions: int | None = None, terminated: bool = True, rewards: np.ndarray | None = None,
            rng: np.random.Generator | None = None, **fields) -> Segment:
    """Returns a valid segment of `steps` steps for the spec: observations, actions and sampled actions drawn
    from `rng` (seeded 0), uniform policies, rewards 1 (or `rewards`), values 0; `fields` override any field."""
    rng = rng or np.random.default_rng(0)
    env, action = spec.env, spec.action
    obs = rng.random((steps + 1, *env.obs_shape)).astype(np.float32)
    if env.obs_dtype == "uint8":
        obs = (obs * 255).astype(np.uint8)
    players = np.full(steps + 1, ONE_PLAYER, np.int8) if env.num_players == 1 else (np.arange(steps + 1) % 2)
    body = dict(
        sender=collector, collector_id=collector, incarnation=incarnation, seq=seq, model_version=0, obs=obs,
        actions=action.random(rng, (steps,)),
        rewards=np.ones(steps, np.float32) if rewards is None else np.asarray(rewards, np.float32),
        root_values=np.zeros(steps + 1, np.float32),
        policies=np.full((steps, spec.policy_size), 1.0 / spec.policy_size, np.float32),
        legal_masks=np.ones((steps, spec.legal_size), bool), to_play=players.astype(np.int8),
        num_positions=steps if positions is None else positions, terminated=terminated,
        sampled_actions=action.random(rng, (steps, spec.num_sampled)) if spec.num_sampled else None,
        chance_outcomes=(rng.integers(0, env.num_chance_outcomes, steps) if env.num_chance_outcomes else None),
    )
    return Segment(**{**body, **fields})


class FlakyCartPole(gym.Env):
    """CartPole-v1 that fails now and then, for the env-fault tests: every `raise_every`-th step raises, every
    `nan_every`-th returns a NaN observation, every `hang_every`-th sleeps `hang_s` first (0: never). Steps are
    counted over the env's whole life, so a reset does not postpone the next failure."""

    def __init__(self, raise_every: int = 0, nan_every: int = 0, hang_every: int = 0, hang_s: float = 5.0):
        self.inner = gym.make("CartPole-v1")
        self.observation_space, self.action_space = self.inner.observation_space, self.inner.action_space
        self.raise_every, self.nan_every, self.hang_every, self.hang_s = raise_every, nan_every, hang_every, hang_s
        self.count = 0

    def reset(self, *, seed=None, options=None):
        return self.inner.reset(seed=seed, options=options)

    def step(self, action):
        self.count += 1
        if self.hang_every and self.count % self.hang_every == 0:
            time.sleep(self.hang_s)
        if self.raise_every and self.count % self.raise_every == 0:
            raise RuntimeError(f"FlakyCartPole: step {self.count} failed")
        obs, reward, terminated, truncated, info = self.inner.step(action)
        if self.nan_every and self.count % self.nan_every == 0:
            obs = np.full_like(obs, np.nan)
        return obs, reward, terminated, truncated, info

    def close(self):
        self.inner.close()
