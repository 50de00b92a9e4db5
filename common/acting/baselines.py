"""Fixed policies that the evaluator measures once, on the same episode seeds as the agent
(`evaluator.baselines`), so that a learning curve can be read against them.

    random            a uniformly random legal action (for any action space)
    spread_heuristic  MPE simple_spread: each agent heads for the landmark that the fewest of the other
                      agents are nearest to (the nearest such landmark), along the axis of the larger
                      distance

A baseline acts through the agent's interface (`act(obs, temperature=None)`), so that `evaluate` plays it
as it plays the agent.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from zenzero.acting.policies import Decision
from zenzero.envs.batch import Observations
from zenzero.specs import ActionSpec

Choose = Callable[[Observations, np.random.Generator], np.ndarray]


class ScriptedAgent:
    """Acts by a fixed rule `choose(obs, rng) -> actions [N, *action_shape]`; its decisions carry no search
    (uniform policy shares, values 0)."""

    def __init__(self, choose: Choose, rng: np.random.Generator):
        self.choose, self.rng = choose, rng

    def act(self, obs: Observations, *, temperature: float | None = None, epsilon: float = 0.0) -> Decision:
        actions = self.choose(obs, self.rng)
        width = max(obs.legal.shape[1], 1)
        return Decision(actions=actions, policy=np.full((len(obs), width), 1.0 / width, np.float32),
                        root_values=np.zeros(len(obs), np.float32))


def random_actions(action: ActionSpec) -> Choose:
    """Returns the rule of uniformly random legal actions of an action space."""
    def choose(obs: Observations, rng: np.random.Generator) -> np.ndarray:
        if action.is_discrete:
            scores = np.where(obs.legal, rng.random(obs.legal.shape), -1.0)
            return scores.argmax(axis=1).astype(np.int64)
        return action.random(rng, (len(obs),))
    return choose


# MPE's discrete moves (mpe2 simple_env: u[0] += a[2] - a[1], u[1] += a[4] - a[3])
_NOOP, _LEFT, _RIGHT, _DOWN, _UP = range(5)


def spread_heuristic(num_agents: int) -> Choose:
    """Returns the heuristic of MPE simple_spread with `num_agents` agents (and as many landmarks).

    An agent's observation starts with its velocity (2), position (2), the landmarks' positions relative to
    it (2 each), then the other agents' (2 each); the rest (communication, padding, ids) is not read.
    """
    n = num_agents

    def choose(obs: Observations, rng: np.random.Generator) -> np.ndarray:
        x = np.asarray(obs.obs, np.float64)
        landmarks = x[:, 4:4 + 2 * n].reshape(-1, n, 1, 2)                  # [N, L, 1, 2] from me
        others = x[:, 4 + 2 * n:4 + 2 * n + 2 * (n - 1)].reshape(-1, 1, n - 1, 2)  # [N, 1, A-1, 2] from me
        to_others = np.linalg.norm(landmarks - others, axis=-1)            # [N, L, A-1]
        nearest = to_others.argmin(axis=1)                                 # [N, A-1]: each other's landmark
        claimed = (nearest[:, None, :] == np.arange(n)[None, :, None]).sum(axis=2)  # [N, L]
        distance = np.linalg.norm(landmarks[:, :, 0], axis=-1)             # [N, L]
        target = (claimed * 1e6 + distance).argmin(axis=1)                  # fewest claims, then nearest
        delta = landmarks[np.arange(len(x)), target, 0]                    # [N, 2]
        horizontal = np.abs(delta[:, 0]) >= np.abs(delta[:, 1])
        actions = np.where(horizontal, np.where(delta[:, 0] > 0, _RIGHT, _LEFT),
                           np.where(delta[:, 1] > 0, _UP, _DOWN))
        return np.where(np.abs(delta).max(axis=1) < 0.02, _NOOP, actions).astype(np.int64)

    return choose


BASELINES = ("random", "spread_heuristic")


def make_baseline(name: str, action: ActionSpec, env_kwargs: dict, rng: np.random.Generator) -> ScriptedAgent:
    """Returns the baseline `name` (one of BASELINES) for an env's action space and `env.kwargs`."""
    if name == "random":
        return ScriptedAgent(random_actions(action), rng)
    if name == "spread_heuristic":
        if action.kind != "discrete" or action.num_actions != 5:
            raise ValueError("spread_heuristic plays MPE's 5 discrete moves (simple_spread with continuous_actions "
                             "false)")
        return ScriptedAgent(spread_heuristic(int(env_kwargs.get("N", 3))), rng)
    raise ValueError(f"unknown baseline {name!r} (known: {', '.join(BASELINES)})")
