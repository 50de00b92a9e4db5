"""Environments: gymnasium ids or `module:Class`, validated at every step."""

from __future__ import annotations

import importlib
import warnings
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from zenzero.config import EnvConfig
from zenzero.messages import EnvSpec


class EnvError(RuntimeError):
    """An environment could not be made or returned something out of its spec."""


def make_env(config: EnvConfig) -> gym.Env:
    """Returns a new environment for a gymnasium id or a `module:Class` path."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium warns about old versions such as -v0
        try:
            if ":" in config.id and "/" not in config.id.split(":")[0]:
                module_name, _, class_name = config.id.partition(":")
                env_class = getattr(importlib.import_module(module_name), class_name)
                env = env_class(**config.kwargs)
            else:
                env = gym.make(config.id, **config.kwargs)
        except Exception as exc:  # whatever the env's own code raises
            raise EnvError(f"env.id {config.id!r}: cannot make the environment: {type(exc).__name__}: {exc}") from exc
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise EnvError(f"env.id {config.id!r}: action space {env.action_space} is not Discrete "
                       "(only discrete actions are supported so far)")
    if not isinstance(env.observation_space, gym.spaces.Box):
        raise EnvError(f"env.id {config.id!r}: observation space {env.observation_space} is not a Box")
    return env


def spec_of(env: gym.Env) -> EnvSpec:
    """Returns the spec of a made environment: uint8 observations stay uint8 (images), others are float32."""
    dtype = "uint8" if env.observation_space.dtype == np.uint8 else "float32"
    return EnvSpec(obs_shape=tuple(int(d) for d in env.observation_space.shape),
                   num_actions=int(env.action_space.n), obs_dtype=dtype)


def env_spec(config: EnvConfig) -> EnvSpec:
    """Returns the observation shape, dtype and number of actions of the configured environment."""
    env = make_env(config)
    try:
        return spec_of(env)
    finally:
        env.close()


def check_observation(obs, spec: EnvSpec, env_id: str) -> np.ndarray:
    """Returns the observation as an array of the spec's dtype; raises EnvError if its shape is wrong or it
    is not finite."""
    array = np.asarray(obs, dtype=spec.obs_dtype)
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


@dataclass
class StepResult:
    obs: np.ndarray          # [N, *obs_shape] of the spec's dtype: next observations (after reset where an episode ended)
    final_obs: np.ndarray    # [N, *obs_shape]: the observation each action led to
    rewards: np.ndarray      # [N] float32
    terminated: np.ndarray   # [N] bool
    truncated: np.ndarray    # [N] bool
    returns: list            # episode returns of the envs whose episode ended, in env order


class EnvBatch:
    """N environments stepped together; an env whose episode ends is reset at once."""

    def __init__(self, config: EnvConfig, num_envs: int, seed: int):
        self.config = config
        self.envs = [make_env(config) for _ in range(num_envs)]
        self.spec = spec_of(self.envs[0])
        self.episode_returns = np.zeros(num_envs)
        self.episode_lengths = np.zeros(num_envs, dtype=np.int64)
        self.obs = np.stack([self._check_obs(env.reset(seed=seed + i)[0]) for i, env in enumerate(self.envs)])

    def legal_masks(self) -> np.ndarray:
        """Returns the legal actions [N, A] (all legal for plain gymnasium envs)."""
        return np.ones((len(self.envs), self.spec.num_actions), dtype=bool)

    def step(self, actions: np.ndarray) -> StepResult:
        """Steps every env with its action; returns the step's outputs, validated."""
        n = len(self.envs)
        next_obs = np.empty_like(self.obs)
        final_obs = np.empty_like(self.obs)
        rewards = np.empty(n, dtype=np.float32)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        returns = []
        for i, (env, action) in enumerate(zip(self.envs, actions)):
            obs, reward, term, trunc, _ = env.step(int(action))
            final_obs[i] = self._check_obs(obs)
            reward = check_reward(reward, self.config.id)
            rewards[i], terminated[i], truncated[i] = reward, bool(term), bool(trunc)
            self.episode_returns[i] += reward
            self.episode_lengths[i] += 1
            if term or trunc:
                returns.append(float(self.episode_returns[i]))
                self.episode_returns[i] = 0.0
                self.episode_lengths[i] = 0
                obs, _ = env.reset()
                obs = self._check_obs(obs)
            next_obs[i] = obs
        self.obs = next_obs
        return StepResult(next_obs, final_obs, rewards, terminated, truncated, returns)

    def _check_obs(self, obs) -> np.ndarray:
        return check_observation(obs, self.spec, self.config.id)

    def close(self) -> None:
        for env in self.envs:
            env.close()
