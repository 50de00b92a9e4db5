"""Reanalyze: fresh targets for stored positions with the newest weights (MuZero Reanalyze, EfficientZero)."""

from __future__ import annotations

import numpy as np

from zenzero.acting.agent import Agent
from zenzero.bus.messages import ReanalyzeJob, ReanalyzeResult
from zenzero.envs.batch import Observations
from zenzero.specs import DataSpec


def reanalyze(agent: Agent, job: ReanalyzeJob, spec: DataSpec, sender: str, *,
              root_noise: bool = True) -> ReanalyzeResult:
    """Returns a job's fresh targets: the agent's search policies of its `obs` and the network's values of its
    `value_obs`, with the agent's current weights. With `root_noise` the searches add the collectors' root
    noise (the policy's exploring search, its action unused), as EfficientZero's and LightZero's reanalyze
    do, so that a policy target is the same kind of estimate as the one collected."""
    policies = np.zeros((0, spec.policy_size), np.float32)
    sampled = np.zeros((0, spec.num_sampled, *spec.action.shape), spec.action.dtype) if spec.num_sampled else None
    if len(job.obs):
        decision = agent.act(Observations(np.asarray(job.obs), np.asarray(job.legal_masks), np.asarray(job.to_play)),
                             temperature=1.0 if root_noise else None)
        policies = decision.policy
        if spec.num_sampled:
            sampled = decision.sampled_actions.astype(spec.action.dtype)
    values = np.zeros(0, np.float32)
    if len(job.value_obs):
        values = agent.model.initial(np.asarray(job.value_obs)).value.astype(np.float32)
    return ReanalyzeResult(sender=sender, job_id=job.job_id, model_version=agent.model.version,
                           policies=policies.astype(np.float32), values=values, sampled_actions=sampled)
