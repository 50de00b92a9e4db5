"""Playing evaluation episodes: the agent searches without noise and plays the most visited action.

`evaluate` serves the evaluator service and `zenzero eval` (zenzero.tools.eval); both play through the
env-stepping loop of `zenzero.envs.batch`.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from zenzero.acting.agent import Agent
from zenzero.config import EnvConfig
from zenzero.envs.adapters import Env, make_env
from zenzero.envs.batch import EnvBatch


class Recorder:
    """An env wrapper that keeps a rendering of every state it shows: `frames` [H, W, 3] uint8, the reset
    state then one after each step (an episode of T steps gives T + 1 frames), each with the step and the
    return so far in its top-left corner (which also keeps GIF writers from merging two frames that look
    the same). `draw(env, frame, step, total)` is given by the caller (zenzero.tools.eval)."""

    def __init__(self, env: Env, draw: Callable):
        self.env, self.draw = env, draw
        self.spec = env.spec
        self.frames: list[np.ndarray] = []
        self.total = 0.0

    def _capture(self) -> None:
        self.frames.append(self.draw(self.env, len(self.frames), self.total))

    def reset(self, seed=None):
        step = self.env.reset(seed=seed)
        self.total = 0.0
        self._capture()
        return step

    def step(self, action):
        step = self.env.step(action)
        self.total += step.reward
        self._capture()
        return step

    def game(self):
        return self.env.game()

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()


def evaluate(env_config: EnvConfig, agent: Agent, episodes: int, seed: int,
             should_continue: Callable[[], bool] = lambda: True, first_env: Env | None = None) -> list[float] | None:
    """Returns the returns of `episodes` episodes played together (seeds seed, seed + 1, ...), or None if
    stopped first. `first_env` (a Recorder, say) plays the first episode instead of a new env.

    Only the episodes still running are searched, so the batch shrinks as episodes end.
    """
    envs = [first_env if first_env is not None and i == 0 else make_env(env_config, training=False)
            for i in range(episodes)]
    batch = EnvBatch(envs, [seed + i for i in range(episodes)], auto_reset=False)
    try:
        while len(active := batch.active):
            if not should_continue():
                return None
            decision = agent.act(batch.observe(active), temperature=None)
            batch.step(decision.actions, active)
        return [float(r) for r in batch.returns]
    finally:
        batch.close()


def return_metrics(returns: list[float]) -> dict[str, float]:
    """Returns the metrics of one evaluation round's returns (what the evaluator publishes)."""
    return {"eval_return_mean": float(np.mean(returns)), "eval_return_std": float(np.std(returns)),
            "eval_episodes": len(returns)}
