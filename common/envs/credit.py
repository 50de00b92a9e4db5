"""Difference rewards for the MPE worlds whose agents share their team's reward (`env.training_reward:
difference`): each agent trains on the team's reward minus what the team would have got without it
(Wolpert and Tumer's difference reward, D_i = G - G_without_i).

In simple_spread every agent is paid the same team term, minus the distance from each landmark to the
agent nearest it, so one agent's move shifts its reward by a few percent of the others' noise, and in
simple_tag every adversary is paid +10 for each catch of any adversary. G_without_i does not depend on
agent i's own move, so D_i ranks agent i's actions as G does, without the part of G that the other agents
make:
- simple_spread: the team term becomes the distance each landmark would be from its nearest other agent,
  less its distance from the nearest agent of all (how much nearer agent i has brought the team); the
  collision penalty, each agent's own, is kept, with the env's `local_ratio` weighting as before;
- simple_tag: an adversary is paid +10 for each good agent it catches itself; the good agents' rewards
  are their own already and are kept.

The evaluator plays the env's own rewards (`make_env(training=False)`), so every reported return is the
env's; the collectors train on these.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from zenzero.envs.base import EnvError, Wrapper

_TAG_CATCH = 10.0  # mpe2 simple_tag: an adversary's reward for each collision of an adversary with a good agent


def _distances(points: np.ndarray, to: np.ndarray) -> np.ndarray:
    """[P, T] Euclidean distances."""
    return np.linalg.norm(points[:, None, :] - to[None, :, :], axis=-1)


def spread_without(world, scenario) -> dict[str, float]:
    """simple_spread: agent -> the team term G_without_i, minus the summed distance from each landmark to the
    nearest agent other than agent i."""
    positions = np.array([a.state.p_pos for a in world.agents], np.float64)
    landmarks = np.array([lm.state.p_pos for lm in world.landmarks], np.float64)
    d = _distances(landmarks, positions)                       # [L, A]
    return {agent.name: -float(np.delete(d, i, axis=1).min(axis=1).sum()) for i, agent in enumerate(world.agents)}


def tag_without(world, scenario) -> dict[str, float]:
    """simple_tag: adversary -> the team term G_without_i, +10 for each catch by the other adversaries."""
    adversaries = [a for a in world.agents if a.adversary]
    good = [a for a in world.agents if not a.adversary]
    catches = {a.name: sum(bool(scenario.is_collision(g, a)) for g in good) for a in adversaries}
    total = sum(catches.values())
    return {a.name: _TAG_CATCH * (total - catches[a.name]) if a.collide else 0.0 for a in adversaries}


# env.id -> its G_without_i, (world, scenario) -> {agent name: value}: the worlds whose team reward this splits
WITHOUT = {"mpe2.simple_spread_v4": spread_without, "mpe2.simple_tag_v4": tag_without}
DIFFERENCE_WORLDS = tuple(WITHOUT)  # the env ids env.training_reward: difference takes


class DifferenceRewards(Wrapper):
    """A PettingZooEnv of an MPE world (`DIFFERENCE_WORLDS`) whose rewards are the difference rewards of the module's
    doc; everything else passes through."""

    def __init__(self, env, env_id: str):
        if env_id not in WITHOUT:
            raise EnvError(f"env.training_reward difference: env.id {env_id!r} is not one of "
                           f"{', '.join(DIFFERENCE_WORLDS)} "
                           "(the worlds whose team reward it knows how to split)")
        super().__init__(env)
        self._without = WITHOUT[env_id]
        self._raw = raw = env.env.unwrapped  # its world is read at each step: the state the step's rewards are of
        if env_id == "mpe2.simple_spread_v4" and len(raw.world.agents) < 2:
            raise EnvError("env.training_reward difference: simple_spread needs at least 2 agents (N >= 2)")
        # simple_spread pays (1 - local_ratio) x the team term; simple_tag's adversaries the team term itself
        ratio = getattr(raw, "local_ratio", None)
        self._team_weight = 1.0 if ratio is None else 1.0 - float(ratio)

    def step(self, actions):
        steps = self.env.step(actions)
        without = self._without(self._raw.world, self._raw.scenario)  # agents the split does not touch are absent
        for slot, step in steps.acted.items():
            name = self.agent_names[slot]
            if name in without:
                steps.acted[slot] = replace(step, reward=step.reward - self._team_weight * without[name])
        return steps
