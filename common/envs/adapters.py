"""The adapters of gymnasium envs (Discrete, Box or MultiDiscrete actions, Box observations) and of the
two-player games of `zenzero.games` behind `Env`, with every output validated.

`zenzero.envs.factory.make_env` picks the adapter for `env.id`. The base types (`Env`, `TimeStep`,
`EnvError`, `Wrapper`) live in `zenzero.envs.base`; they are importable from here too, as they were before
the factory and the base types had modules of their own.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from zenzero.envs.base import (
    Env,
    EnvError,
    TimeStep,
    Wrapper,
    action_spec_of,
    check_legal,
    check_observation,
    check_reward,
    discretised,
    legal_size,
    native_action,
)
from zenzero.games import Game, make_game
from zenzero.specs import ActionSpec, EnvSpec

__all__ = ["GymEnv", "GameEnv", "Env", "EnvError", "TimeStep", "Wrapper"]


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
