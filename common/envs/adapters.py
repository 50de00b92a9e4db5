"""Environments behind one interface (`Env`): gymnasium envs (Discrete, Box or MultiDiscrete actions, Box
observations) and the two-player games of `zenzero.games`, with every output validated.

`make_env(config)` picks the adapter from `env.id`: a game name of `zenzero.games.GAMES`, `2048`
(`zenzero.envs.game2048`), an Atari or MinAtar id (`zenzero.envs.images`), a MiniGrid id
(`zenzero.envs.minigrid`), a PettingZoo module such as `mpe2.simple_spread_v4` (`zenzero.envs.multiagent`:
many agents), `gobigger/<config>` (`zenzero.envs.gobigger`), a `module:Class` of your own, or any gymnasium
id. A `module:Class` may be a gymnasium env, a PettingZoo parallel env, or implement `Env` (or
`MultiAgentEnv`) itself (it then has a `spec` attribute).
"""

from __future__ import annotations

import importlib
import logging
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import gymnasium as gym
import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs.spec import ONE_PLAYER, ActionSpec, EnvSpec
from zenzero.games import GAMES, Game, make_game

if TYPE_CHECKING:
    from zenzero.envs.multiagent import MultiAgentEnv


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


class GymEnv:
    """A gymnasium environment behind `Env`. Legal actions come from `info["action_mask"]` where the env
    gives one (gymnasium's convention), else every action is legal. With `action_bins` a Box action space
    becomes a factored one (`discretised`): the env is stepped with each dimension's chosen value."""

    def __init__(self, env: gym.Env, env_id: str, action_bins: int = 0):
        self.env = env
        self.env_id = env_id
        if not isinstance(env.observation_space, gym.spaces.Box):
            raise EnvError(f"env.id {env_id!r}: observation space {env.observation_space} is not a Box")
        dtype = "uint8" if env.observation_space.dtype == np.uint8 else "float32"
        action = action_spec_of(env.action_space, env_id)
        self._bin_values = None
        if action_bins:
            action, self._bin_values = discretised(action, action_bins, env_id)
        self.spec = EnvSpec(tuple(int(d) for d in env.observation_space.shape), action, dtype)
        self._all_legal = np.ones(legal_size(self.spec), bool)

    def _legal(self, info) -> np.ndarray:
        mask = info.get("action_mask") if isinstance(info, dict) else None
        return self._all_legal if mask is None else check_legal(mask, self.spec, self.env_id)

    def reset(self, seed: int | None = None) -> TimeStep:
        obs, info = self.env.reset(seed=seed)
        return TimeStep(check_observation(obs, self.spec, self.env_id), self._legal(info))

    def step(self, action: np.ndarray) -> TimeStep:
        obs, reward, terminated, truncated, info = self.env.step(self._native(action))
        return TimeStep(check_observation(obs, self.spec, self.env_id), self._legal(info),
                        reward=check_reward(reward, self.env_id), terminated=bool(terminated),
                        truncated=bool(truncated))

    def _native(self, action: np.ndarray):
        return native_action(self.spec.action, action, self.env.action_space.dtype, self._bin_values)

    def game(self) -> None:
        return None

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()


class GameEnv:
    """A two-player game of `zenzero.games` behind `Env`: observations from the view of the player to move,
    legal masks from the rules as the agent acts on them (`Game.acting_mask`), and the reward of the player
    who moved (1 for a winning move, -1 for a losing one, where the game's outcome is decided)."""

    def __init__(self, env_id: str, **kwargs):
        self.env_id = env_id
        self.kwargs = kwargs
        try:
            self.state: Game = make_game(env_id, **kwargs)
        except ValueError as exc:
            raise EnvError(str(exc)) from None
        obs = np.asarray(self.state.observation(), np.float32)
        self.spec = EnvSpec(obs.shape, ActionSpec("discrete", (), int(self.state.num_actions)), "float32",
                            num_players=2)

    def _timestep(self, reward: float = 0.0) -> TimeStep:
        terminal = self.state.is_terminal()
        legal = self.state.acting_mask() if not terminal else np.ones(self.spec.num_actions, bool)
        return TimeStep(check_observation(self.state.observation(), self.spec, self.env_id),
                        check_legal(legal, self.spec, self.env_id), to_play=int(self.state.to_play()),
                        reward=reward, terminated=terminal)

    def reset(self, seed: int | None = None) -> TimeStep:
        self.state = make_game(self.env_id, **self.kwargs)
        return self._timestep()

    def step(self, action: np.ndarray) -> TimeStep:
        try:
            reward = check_reward(self.state.step(int(action)), self.env_id)
        except ValueError as exc:
            raise EnvError(f"env.id {self.env_id!r}: {exc}") from None
        if self.state.is_terminal():
            reward -= self.state.terminal_value()  # the outcome is given from the view of the player to move
        return self._timestep(reward)

    def game(self) -> Game:
        return self.state

    def render(self):
        return None

    def close(self) -> None:
        pass


def _log_mujoco_warnings(env_id: str) -> None:
    """Sends MuJoCo's warnings to this process's log: by default MuJoCo appends them to MUJOCO_LOG.TXT in the
    working directory (gymnasium's HalfCheetah-v5 model uses an attribute that MuJoCo 4 deprecates)."""
    try:
        entry = gym.spec(env_id).entry_point
    except Exception:  # not a registered id
        return
    if isinstance(entry, str) and "mujoco" in entry:
        import mujoco

        mujoco.set_mju_user_warning(lambda text: logging.getLogger("zenzero.envs").warning("MuJoCo: %s", text))


def is_minigrid(env_id: str) -> bool:
    return env_id.startswith(("MiniGrid-", "BabyAI-"))


def make_env(config: EnvConfig, *, training: bool = True, **kwargs) -> "Env | MultiAgentEnv":
    """Returns a new environment for `env.id` (see the module docstring); `kwargs` go to its constructor
    besides `env.kwargs`. `training` False (the evaluator's) plays whole, unclipped Atari games and the env's own
    rewards of many agents (no `env.training_reward` split)."""
    from zenzero.envs import images, multiagent  # import this module

    kwargs = {**config.kwargs, **kwargs}
    if config.id in GAMES:
        return GameEnv(config.id, **kwargs)
    if config.id == "2048":
        from zenzero.envs.game2048 import Game2048

        try:
            return Game2048(**kwargs)
        except (TypeError, ValueError) as exc:
            raise EnvError(f"env.id '2048': {exc}") from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium warns about old versions such as -v0
        try:
            if images.is_minatar(config.id):
                return images.MinAtarEnv(config, **kwargs)
            if is_minigrid(config.id):
                from zenzero.envs.minigrid import MiniGridEnv

                return MiniGridEnv(config, **kwargs)
            if config.id.startswith("gobigger/"):
                from zenzero.envs.gobigger import GoBiggerEnv

                return GoBiggerEnv(config, **kwargs)
            if images.is_atari(config.id):
                env = images.make_atari(config, training, **kwargs)
            elif multiagent.is_pettingzoo_id(config.id):
                env = multiagent.import_parallel_env(config, **kwargs)
            elif ":" in config.id and "/" not in config.id.split(":")[0]:
                module_name, _, class_name = config.id.partition(":")
                env = getattr(importlib.import_module(module_name), class_name)(**kwargs)
            else:
                _log_mujoco_warnings(config.id)
                env = gym.make(config.id, **kwargs)
        except EnvError:
            raise
        except Exception as exc:  # whatever the env's own code raises
            raise EnvError(f"env.id {config.id!r}: cannot make the environment: {type(exc).__name__}: {exc}") from exc
    if isinstance(getattr(env, "spec", None), EnvSpec):
        return env  # implements Env (or MultiAgentEnv) itself
    if multiagent.is_parallel_env(env):
        env = multiagent.PettingZooEnv(env, config.id, agent_id=config.agent_id)
        if training and config.training_reward == "difference":
            from zenzero.envs.credit import DifferenceRewards

            env = DifferenceRewards(env, config.id)
        return env
    return GymEnv(env, config.id, config.action_bins)


def env_spec(config: EnvConfig) -> EnvSpec:
    """Returns the spec of the configured environment (made once and closed)."""
    env = make_env(config)
    try:
        return env.spec
    finally:
        env.close()
