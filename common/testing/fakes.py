"""Fakes of the role interfaces, small enough for a whole run in seconds: an environment, a network, and a
builder of valid segments. Configs name them like any env or network of your own:

    env.id: zenzero.testing.fakes:FakeEnv
    algorithm.network: zenzero.testing.fakes:FakeNetwork
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from zenzero.bus.messages import DataSpec, Segment
from zenzero.config import AlgorithmConfig
from zenzero.envs.adapters import TimeStep
from zenzero.envs.spec import ONE_PLAYER, EnvSpec
from zenzero.models.protocol import NetworkOutput, RootOutput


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
    """Implements `zenzero.envs.adapters.Env`: a corridor of `length` cells; action 1 steps right (reward 1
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


class FakeNetwork(nn.Module):
    """Implements `zenzero.models.protocol.Network` with one linear layer per function (discrete actions)."""

    def __init__(self, spec: EnvSpec, algo: AlgorithmConfig):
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
