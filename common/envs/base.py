"""What every environment module shares: the interface the collectors and the evaluator step (`Env`), what
it shows (`TimeStep`), its error (`EnvError`), a `Wrapper` that passes an env through, and the checks and
action conversions the adapters apply to what an environment returns.

The adapters (`zenzero.envs.adapters`, `images`, `minigrid`, `multiagent`, `game2048`, `gobigger`, `credit`)
build on this module; `zenzero.envs.factory.make_env` picks one of them for `env.id`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import gymnasium as gym
import numpy as np

from zenzero.specs import ONE_PLAYER, ActionSpec, EnvSpec

if TYPE_CHECKING:
    from zenzero.games import Game


class EnvError(RuntimeError):
    """An environment could not be made or returned something out of its spec."""


@dataclass(frozen=True)
class TimeStep:
    """What an environment shows after a reset or a step.

    obs         [*obs_shape] of the spec's dtype
    legal       [L] bool: legal actions (L = num_actions for discrete actions, 0 for other action spaces)
    to_play     the player to move (`ONE_PLAYER` in one-player environments)
    reward      the reward of the player who acted (0 after a reset)
    terminated  the episode ended in a terminal state; truncated: it was cut (a time limit)
    chance      the outcome of chance after the action, in [0, spec.num_chance_outcomes), where the env
                exposes it; else -1
    """

    obs: np.ndarray
    legal: np.ndarray
    to_play: int = ONE_PLAYER
    reward: float = 0.0
    terminated: bool = False
    truncated: bool = False
    chance: int = -1


class Env(Protocol):
    """One environment, as the collectors and the evaluator step it."""

    spec: EnvSpec

    def reset(self, seed: int | None = None) -> TimeStep: ...
    def step(self, action: np.ndarray) -> TimeStep: ...
    def game(self) -> Game | None: ...                 # the simulator state for AlphaZero search, else None
    def render(self) -> np.ndarray | None: ...         # [H, W, 3] uint8 where the env renders
    def close(self) -> None: ...


class Wrapper:
    """An env (`Env` or `MultiAgentEnv`) behind another that changes part of what it does: everything passes
    through (its spec and, for many agents, its agent names) but what a subclass overrides."""

    def __init__(self, env):
        self.env = env
        self.spec = env.spec
        if hasattr(env, "agent_names"):
            self.agent_names = env.agent_names

    def reset(self, seed: int | None = None):
        return self.env.reset(seed=seed)

    def step(self, action):
        return self.env.step(action)

    def game(self):
        return self.env.game()

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()


def legal_size(spec: EnvSpec) -> int:
    """Returns the width of legal masks: the number of actions for discrete actions, else 0."""
    return spec.num_actions if spec.action.is_discrete else 0


def check_observation(obs, spec: EnvSpec, env_id: str) -> np.ndarray:
    """Returns the observation as an array of the spec's dtype; raises EnvError if its shape is wrong or it
    is not finite."""
    try:
        array = np.asarray(obs, dtype=spec.obs_dtype)
    except (TypeError, ValueError) as exc:
        raise EnvError(f"env.id {env_id!r}: observation that is not an array of numbers: {exc}") from None
    if array.shape != spec.obs_shape:
        raise EnvError(f"env.id {env_id!r}: observation of shape {array.shape}, expected {spec.obs_shape}")
    if not np.isfinite(array).all():
        raise EnvError(f"env.id {env_id!r}: observation with NaN or infinite values")
    return array


def check_reward(reward, env_id: str) -> float:
    """Returns the reward as a float; raises EnvError if it is not a finite number."""
    try:
        value = float(reward)
    except (TypeError, ValueError):
        raise EnvError(f"env.id {env_id!r}: step returned a reward that is not a number: {reward!r}") from None
    if not np.isfinite(value):
        raise EnvError(f"env.id {env_id!r}: step returned a non-finite reward {value}")
    return value


def check_legal(mask, spec: EnvSpec, env_id: str) -> np.ndarray:
    """Returns a legal mask [L] bool; raises EnvError if its shape is wrong or no action is legal."""
    array = np.asarray(mask).astype(bool)
    if array.shape != (legal_size(spec),):
        raise EnvError(f"env.id {env_id!r}: legal mask of shape {array.shape}, expected ({legal_size(spec)},)")
    if array.size and not array.any():
        raise EnvError(f"env.id {env_id!r}: no legal action in a state that is not terminal")
    return array


def action_spec_of(space: gym.Space, env_id: str) -> ActionSpec:
    """Returns the ActionSpec of a gymnasium action space; raises EnvError for one not supported."""
    if isinstance(space, gym.spaces.Discrete):
        return ActionSpec("discrete", (), int(space.n))
    if isinstance(space, gym.spaces.Box) and len(space.shape) == 1:
        low, high = np.asarray(space.low, np.float64), np.asarray(space.high, np.float64)
        if not (np.isfinite(low).all() and np.isfinite(high).all()):
            raise EnvError(f"env.id {env_id!r}: action space {space} has unbounded dimensions")
        return ActionSpec("continuous", (int(space.shape[0]),), 0, tuple(low.tolist()), tuple(high.tolist()))
    if isinstance(space, gym.spaces.MultiDiscrete) and space.nvec.ndim == 1 and len(set(space.nvec.tolist())) == 1:
        return ActionSpec("factored", (int(space.nvec.shape[0]),), int(space.nvec[0]))
    raise EnvError(f"env.id {env_id!r}: action space {space} is not supported (Discrete, a 1-d bounded Box, or "
                   "MultiDiscrete with equal sizes)")


def discretised(action: ActionSpec, bins: int, env_id: str) -> tuple[ActionSpec, np.ndarray]:
    """Returns the factored spec of a continuous action space cut into `bins` values per dimension, and the
    values [D, bins] (evenly spaced from low to high, both included)."""
    if action.kind != "continuous":
        raise EnvError(f"env.action_bins: env.id {env_id!r} has {action.kind} actions, not a Box to discretise")
    if bins < 2:
        raise EnvError(f"env.action_bins: expected 0 (continuous) or at least 2 values per dimension, got {bins}")
    values = np.linspace(action.low, action.high, bins, axis=1).astype(np.float32)
    return ActionSpec("factored", action.shape, bins), values


def native_action(spec: ActionSpec, action: np.ndarray, dtype, bin_values: np.ndarray | None = None):
    """Returns an action as a gymnasium space of `dtype` takes it: an int for discrete actions, each
    dimension's value for a discretised Box (`bin_values` [D, bins] of `discretised`), continuous ones
    clipped to the bounds."""
    if spec.kind == "discrete":
        return int(action)
    if bin_values is not None:
        return bin_values[np.arange(spec.shape[0]), np.asarray(action, np.int64)].astype(dtype)
    if spec.kind == "continuous":
        return np.clip(np.asarray(action, np.float32), spec.low, spec.high).astype(dtype)
    return np.asarray(action, np.int64)
