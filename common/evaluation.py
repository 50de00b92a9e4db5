"""Playing evaluation episodes: search without noise, the most visited action."""

from __future__ import annotations

from typing import Callable

import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs import check_observation, check_reward, make_env
from zenzero.model import InferenceModel
from zenzero.search import SearchParams
from zenzero.selfplay import SearchAgent


def evaluate(env_config: EnvConfig, model: InferenceModel, params: SearchParams, episodes: int, seed: int,
             should_continue: Callable[[], bool] = lambda: True) -> list[float] | None:
    """Returns the returns of `episodes` episodes played together, or None if stopped first.

    Only the episodes still running are searched, so the batch shrinks as episodes end.
    """
    envs = [make_env(env_config) for _ in range(episodes)]
    shape = envs[0].observation_space.shape
    num_actions = int(envs[0].action_space.n)
    agent = SearchAgent(model, params, np.random.default_rng(seed))
    obs = [check_observation(env.reset(seed=seed + i)[0], shape, env_config.id) for i, env in enumerate(envs)]
    returns = [0.0] * episodes
    active = list(range(episodes))
    try:
        while active:
            if not should_continue():
                return None
            decision = agent.act(np.stack([obs[i] for i in active]), np.ones((len(active), num_actions), bool),
                                 temperature=None)
            still = []
            for i, action in zip(active, decision.actions):
                o, reward, terminated, truncated, _ = envs[i].step(int(action))
                returns[i] += check_reward(reward, env_config.id)
                if not (terminated or truncated):
                    obs[i] = check_observation(o, shape, env_config.id)
                    still.append(i)
            active = still
        return returns
    finally:
        for env in envs:
            env.close()
