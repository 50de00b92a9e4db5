"""The agent: acts for N observations with one batched search, through the search policy of its algorithm.

`zenzero.algorithms.make_agent(model, config, action_spec, rng)` gives it the `SearchPolicy` of the config's
algorithm (`zenzero.acting.policies`); the collector, the evaluator, the reanalyzers and `zenzero eval` all
act through `Agent.act`, never through a loop of their own.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from zenzero.acting.exploration import epsilon_greedy
from zenzero.acting.policies import Decision, SearchPolicy
from zenzero.envs.batch import Observations
from zenzero.models.protocol import Model
from zenzero.specs import ActionSpec


class Agent:
    """Acts for N observations with a model and one search policy."""

    def __init__(self, model: Model, policy: SearchPolicy, rng: np.random.Generator, action: ActionSpec | None = None):
        self.model = model
        self.policy = policy
        self.rng = rng
        self.action = action

    def act(self, obs: Observations, *, temperature: float | None, epsilon: float = 0.0) -> Decision:
        """Searches from each observation and returns the actions to play with their training targets;
        `temperature` None evaluates (no noise, the most visited action). When exploring, `epsilon` is the
        probability of playing a uniformly random legal action instead (`zenzero.acting.exploration`)."""
        decision = self.policy(self.model, obs, self.rng, temperature)
        if temperature is None or epsilon <= 0.0:
            return decision
        action = self.action
        if action is None:  # an agent made without its action spec: discrete actions, from the legal masks
            if obs.legal.shape[1] == 0:
                raise ValueError("epsilon-greedy over continuous actions needs the agent's action spec "
                                 "(Agent(model, policy, rng, action))")
            action = ActionSpec("discrete", (), obs.legal.shape[1])
        return dataclasses.replace(decision, actions=epsilon_greedy(self.rng, decision.actions, obs.legal,
                                                                    action, epsilon))

    def values(self, obs: Observations) -> np.ndarray:
        """Returns the search values [N] of observations, searched without noise."""
        return self.act(obs, temperature=None).root_values
