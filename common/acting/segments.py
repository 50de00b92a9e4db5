"""Cutting the steps that collectors play into game segments (`zenzero.bus.messages.Segment`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from zenzero.acting.agent import Agent
from zenzero.acting.policies import Decision
from zenzero.bus.messages import Segment
from zenzero.envs.batch import Observations, StepResult
from zenzero.specs import DataSpec

_STEP_FIELDS = ("obs", "actions", "rewards", "root_values", "policies", "sampled", "legal", "to_play", "chances")


@dataclass
class _Pending:
    """Steps of one env's current episode that are not yet fully sent."""

    obs: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    rewards: list = field(default_factory=list)
    root_values: list = field(default_factory=list)
    policies: list = field(default_factory=list)
    sampled: list = field(default_factory=list)
    legal: list = field(default_factory=list)
    to_play: list = field(default_factory=list)
    chances: list = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.actions)

    def drop_first(self, n: int) -> None:
        for name in _STEP_FIELDS:
            del getattr(self, name)[:n]


class SegmentBuilder:
    """Collects the steps of N rows (envs, or agents of envs) and emits segments of `segment_length` positions.

    A segment is sent once `tail` more steps are known (enough for the unroll and n-step targets of its
    last position), or when its episode ends; the tail steps are the start of the next segment.
    """

    def __init__(self, collector_id: str, spec: DataSpec, num_envs: int, segment_length: int, tail: int,
                 incarnation: int = 0):
        self.collector_id = collector_id
        self.spec = spec
        self.incarnation = incarnation
        self.segment_length = segment_length
        self.tail = tail
        self.pending = [_Pending() for _ in range(num_envs)]
        self.next_seq = 0
        self.dropped_steps = 0  # steps of episodes whose env failed, never sent

    def add(self, observed: Observations, decision: Decision, step: StepResult, model_version: int,
            final_values: np.ndarray | None = None) -> list[Segment]:
        """Records one step of the rows `step.rows` (`observed` what the agent acted on, `step` what
        followed; the rows of `zenzero.envs.batch.EnvBatch`, one per env or per agent); returns the segments
        that became complete. `final_values` [M]: the search values of `step.final` where an episode was
        truncated (its last targets bootstrap from them); None when no episode was."""
        if final_values is None and np.any(step.truncated):
            raise ValueError("final_values: the search values of the final observations are needed where an "
                             "episode was truncated")
        out = []
        broken = step.broken if len(step.broken) else np.zeros(len(step.rows), bool)
        for i, row in enumerate(step.rows):
            p = self.pending[row]
            if broken[i]:  # its env failed: the episode's steps not yet sent are dropped with it
                self.dropped_steps += len(p)
                p.drop_first(len(p))
                continue
            p.obs.append(observed.obs[i])
            p.actions.append(decision.actions[i])
            p.rewards.append(step.rewards[i])
            p.root_values.append(decision.root_values[i])
            p.policies.append(decision.policy[i])
            p.sampled.append(None if decision.sampled_actions is None else decision.sampled_actions[i])
            p.legal.append(observed.legal[i])
            p.to_play.append(observed.to_play[i])
            p.chances.append(step.chance[i])
            last = (step.final.obs[i], step.final.to_play[i])
            if step.terminated[i] or step.truncated[i]:
                last_value = 0.0 if step.terminated[i] else float(final_values[i])
                while len(p):
                    out.append(self._emit(p, min(self.segment_length, len(p)), last, last_value,
                                          bool(step.terminated[i]), model_version))
            elif len(p) == self.segment_length + self.tail:
                # no target of this segment's positions reaches o_T: its value is not needed (nor known yet)
                out.append(self._emit(p, self.segment_length, last, 0.0, False, model_version))
        return out

    def _emit(self, p: _Pending, positions: int, last: tuple, last_value: float, terminated: bool,
              model_version: int) -> Segment:
        steps = len(p)
        last_obs, last_to_play = last
        spec = self.spec
        segment = Segment(
            sender=self.collector_id, collector_id=self.collector_id, incarnation=self.incarnation, seq=self.next_seq,
            model_version=model_version,
            obs=np.stack([*p.obs, last_obs]).astype(spec.env.obs_dtype),
            actions=np.asarray(p.actions, dtype=spec.action.dtype).reshape(steps, *spec.action.shape),
            rewards=np.asarray(p.rewards, dtype=np.float32),
            root_values=np.asarray([*p.root_values, last_value], dtype=np.float32),
            policies=np.stack(p.policies).astype(np.float32),
            legal_masks=np.stack(p.legal).astype(bool).reshape(steps, spec.legal_size),
            to_play=np.asarray([*p.to_play, last_to_play], dtype=np.int8),
            num_positions=positions,
            terminated=terminated,
            sampled_actions=np.stack(p.sampled).astype(spec.action.dtype) if spec.num_sampled else None,
            chance_outcomes=np.asarray(p.chances, np.int64) if spec.env.num_chance_outcomes else None,
        )
        self.next_seq += 1
        p.drop_first(positions)
        return segment


def final_values(agent: Agent, step: StepResult) -> np.ndarray | None:
    """Returns the search values [M] of the observations where episodes were truncated (0 elsewhere): their
    last n-step targets bootstrap from them. None when no episode was truncated."""
    cut = np.flatnonzero(step.truncated)
    if cut.size == 0:
        return None
    values = np.zeros(len(step.rows))
    values[cut] = agent.values(step.final.select(cut))
    return values
