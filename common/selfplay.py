"""Acting with search, and cutting the played steps into game segments."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from zenzero.messages import ReanalyzeJob, ReanalyzeResult, Segment
from zenzero.model import InferenceModel
from zenzero.search import SearchParams, dirichlet_noise, muzero_search, sample_actions


@dataclass
class Decision:
    actions: np.ndarray       # [N] int64
    policy: np.ndarray        # [N, A] float64: the search policy, the training target
    root_values: np.ndarray   # [N] float64


class SearchAgent:
    """Chooses actions for N observations with one batched search over the model."""

    def __init__(self, model: InferenceModel, params: SearchParams, rng: np.random.Generator):
        self.model = model
        self.params = params
        self.rng = rng

    def act(self, obs: np.ndarray, legal_masks: np.ndarray, *, temperature: float | None) -> Decision:
        """Searches from each observation and returns the actions to play.

        Exploring (temperature given): pUCT samples from the visit counts at the temperature with Dirichlet
        noise at the root; Gumbel plays its chosen action with Gumbel noise. Evaluating (temperature None):
        the most visited action, or Gumbel's choice without noise.
        """
        latent, logits, values = self.model.initial(obs)
        explore = temperature is not None
        if self.params.gumbel:
            scale = self.params.gumbel_scale if explore else 0.0
            gumbel = (self.rng.gumbel(size=legal_masks.shape) * scale).astype(np.float32)
            result = muzero_search(latent, logits, values, legal_masks, self.model.recurrent, self.params,
                                   gumbel=gumbel)
            return Decision(result.action, result.policy, result.root_values)
        noise = dirichlet_noise(self.rng, legal_masks, self.params.dirichlet_alpha) if explore else None
        result = muzero_search(latent, logits, values, legal_masks, self.model.recurrent, self.params, noise=noise)
        if explore:
            actions = sample_actions(self.rng, result.visit_counts, temperature)
        else:
            actions = result.visit_counts.argmax(axis=1).astype(np.int64)
        return Decision(actions, result.policy, result.root_values)

    def values(self, obs: np.ndarray, legal_masks: np.ndarray) -> np.ndarray:
        """Returns the search values [N] of observations, searched without noise."""
        return self.act(obs, legal_masks, temperature=None).root_values


def reanalyze(agent: SearchAgent, job: ReanalyzeJob, num_actions: int, sender: str) -> ReanalyzeResult:
    """Returns a job's fresh targets: search policies of its `obs` and the network's values of its
    `value_obs`, with the agent's current weights."""
    policies = np.zeros((0, num_actions), np.float32)
    if len(job.obs):
        legal = np.ones((len(job.obs), num_actions), bool)
        policies = agent.act(np.asarray(job.obs), legal, temperature=None).policy.astype(np.float32)
    values = np.zeros(0, np.float32)
    if len(job.value_obs):
        values = agent.model.initial(np.asarray(job.value_obs))[2].astype(np.float32)
    return ReanalyzeResult(sender=sender, job_id=job.job_id, model_version=agent.model.version,
                           policies=policies, values=values)


@dataclass
class _Pending:
    """Steps of one env's current episode that are not yet fully sent."""

    obs: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    rewards: list = field(default_factory=list)
    root_values: list = field(default_factory=list)
    policies: list = field(default_factory=list)
    legal_masks: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.actions)

    def drop_first(self, n: int) -> None:
        for name in ("obs", "actions", "rewards", "root_values", "policies", "legal_masks"):
            del getattr(self, name)[:n]


class SegmentBuilder:
    """Collects the steps of N envs and emits segments of `segment_length` positions.

    A segment is sent once `tail` more steps are known (enough for the unroll and n-step targets of its
    last position), or when its episode ends; the tail steps are the start of the next segment.
    """

    def __init__(self, collector_id: str, num_envs: int, segment_length: int, tail: int, incarnation: int = 0,
                 obs_dtype: str = "float32"):
        self.collector_id = collector_id
        self.obs_dtype = obs_dtype
        self.incarnation = incarnation
        self.segment_length = segment_length
        self.tail = tail
        self.pending = [_Pending() for _ in range(num_envs)]
        self.next_seq = 0

    def add(self, obs: np.ndarray, legal_masks: np.ndarray, decision: Decision, rewards: np.ndarray,
            final_obs: np.ndarray, terminated: np.ndarray, truncated: np.ndarray, model_version: int,
            final_values: np.ndarray | None = None) -> list[Segment]:
        """Records one step of every env; returns the segments that became complete. `final_values` [N]:
        the search values of `final_obs` where an episode was truncated (its last targets bootstrap from
        them); None when no episode was."""
        if final_values is None and np.any(truncated):
            raise ValueError("final_values: the search values of final_obs are needed where an episode was truncated")
        policies = decision.policy.astype(np.float32)
        out = []
        for i, p in enumerate(self.pending):
            p.obs.append(obs[i])
            p.actions.append(decision.actions[i])
            p.rewards.append(rewards[i])
            p.root_values.append(decision.root_values[i])
            p.policies.append(policies[i])
            p.legal_masks.append(legal_masks[i])
            if terminated[i] or truncated[i]:
                last_value = 0.0 if terminated[i] else float(final_values[i])
                while len(p):
                    out.append(self._emit(p, min(self.segment_length, len(p)), final_obs[i], last_value,
                                          bool(terminated[i]), model_version))
            elif len(p) == self.segment_length + self.tail:
                # no target of this segment's positions reaches o_T: its value is not needed (nor known yet)
                out.append(self._emit(p, self.segment_length, final_obs[i], 0.0, False, model_version))
        return out

    def _emit(self, p: _Pending, positions: int, last_obs: np.ndarray, last_value: float, terminated: bool,
              model_version: int) -> Segment:
        steps = len(p)
        segment = Segment(
            sender=self.collector_id, collector_id=self.collector_id, incarnation=self.incarnation, seq=self.next_seq,
            model_version=model_version,
            obs=np.stack([*p.obs, last_obs]).astype(self.obs_dtype),
            actions=np.asarray(p.actions, dtype=np.int64),
            rewards=np.asarray(p.rewards, dtype=np.float32),
            root_values=np.asarray([*p.root_values, last_value], dtype=np.float32),
            policies=np.stack(p.policies).astype(np.float32),
            legal_masks=np.stack(p.legal_masks).astype(bool),
            to_play=np.zeros(steps + 1, dtype=np.int8),
            num_positions=positions,
            terminated=terminated,
        )
        self.next_seq += 1
        p.drop_first(positions)
        return segment
