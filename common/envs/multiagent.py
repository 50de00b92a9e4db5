"""Environments of many agents: PettingZoo parallel environments behind one interface (`MultiAgentEnv`),
for the independent-learning paradigm of the LightZero paper: every agent treats the others as part of its
environment, all agents share one network, and each searches on its own.

An environment has a fixed list of *slots*, one per agent that may ever take part (PettingZoo's
`possible_agents`); agents come and go as the environment says (its `agents` after each step). The
env-stepping loop (`zenzero.envs.batch.EnvBatch`) gives every slot of every environment a row of its
own: one observation, one search and one game segment per agent per step, and all agents of all
environments searched in one batch. A one-agent `Env` is the case of one slot (`SoloEnv`).

The observations of all agents are flattened and zero-padded to the widest one (the shared network takes
one shape); `env.agent_id` appends a one-hot of the agent's slot (so that agents of different roles can
be told apart). All agents must have the same action space. An agent's episode is its time in one
episode of the environment: it ends when the environment flags the agent terminated or truncated (or
drops it from its agents without a flag: terminated); the environment's episode ends when no agent is
left.

`env.id` names a PettingZoo module with a `parallel_env` function, such as `mpe2.simple_spread_v4`, or a
`module:Class` that makes a PettingZoo `ParallelEnv`.
"""

from __future__ import annotations

import importlib
import re
from dataclasses import dataclass
from typing import Protocol

import gymnasium as gym
import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs.base import (
    EnvError,
    TimeStep,
    Wrapper,
    action_spec_of,
    check_legal,
    check_reward,
    legal_size,
    native_action,
)
from zenzero.specs import EnvSpec

_MODULE_ID = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_]\w*)+$")


@dataclass(frozen=True)
class AgentSteps:
    """What one step of a multi-agent environment showed.

    acted   slot -> what that agent's action led to (its reward; terminated or truncated where it left)
    joined  slot -> the first time step of an agent that appeared in this step
    """

    acted: dict[int, TimeStep]
    joined: dict[int, TimeStep]


class MultiAgentEnv(Protocol):
    """An environment of several agents, as `EnvBatch` steps it (see the module's doc)."""

    spec: EnvSpec                      # one agent's observations and actions (every agent's, padded)
    agent_names: tuple[str, ...]       # slot i is agent_names[i]

    def reset(self, seed: int | None = None) -> dict[int, TimeStep]: ...   # the agents present at the start
    def step(self, actions: dict[int, np.ndarray]) -> AgentSteps: ...      # an action for every agent present
    def game(self) -> None: ...
    def render(self) -> np.ndarray | None: ...
    def close(self) -> None: ...


def team_of(agent_name: str) -> str:
    """Returns the team of an agent: its name without a trailing `_<number>` (`adversary_2` -> `adversary`)."""
    return re.sub(r"_\d+$", "", agent_name)


class SoloEnv(Wrapper):
    """A one-agent `Env` as a `MultiAgentEnv` of one slot."""

    agent_names = ("agent",)

    def reset(self, seed: int | None = None) -> dict[int, TimeStep]:
        return {0: self.env.reset(seed=seed)}

    def step(self, actions: dict[int, np.ndarray]) -> AgentSteps:
        return AgentSteps({0: self.env.step(actions[0])}, {})


def as_multi_agent(env) -> MultiAgentEnv:
    """Returns the env as a MultiAgentEnv: itself if it is one (it has `agent_names`), else a SoloEnv."""
    return env if hasattr(env, "agent_names") else SoloEnv(env)


def is_parallel_env(env) -> bool:
    """Returns whether `env` is a PettingZoo parallel environment (it has `possible_agents` and a `step`
    that takes a dict)."""
    return hasattr(env, "possible_agents") and callable(getattr(env, "observation_space", None)) \
        and callable(getattr(env, "step", None))


def is_pettingzoo_id(env_id: str) -> bool:
    """Returns whether `env.id` names a module path (`mpe2.simple_spread_v4`): gymnasium ids have no dots."""
    return bool(_MODULE_ID.match(env_id))


def import_parallel_env(config: EnvConfig, **kwargs):
    """Returns the PettingZoo parallel environment that `env.id`'s module (one with `parallel_env`) makes;
    `make_env` puts it behind MultiAgentEnv."""
    try:
        module = importlib.import_module(config.id)
    except ImportError as exc:
        hint = " (pip install 'zenzero[multiagent]')" if config.id.split(".")[0] in ("mpe2", "pettingzoo") else ""
        raise EnvError(f"env.id {config.id!r}: cannot import it: {exc}{hint}") from None
    if not callable(getattr(module, "parallel_env", None)):
        raise EnvError(f"env.id {config.id!r}: the module has no parallel_env() (a PettingZoo environment module "
                       "such as mpe2.simple_spread_v4)")
    return module.parallel_env(**kwargs)


class PettingZooEnv:
    """A PettingZoo parallel environment behind `MultiAgentEnv` (see the module's doc). Legal actions come
    from each agent's `info["action_mask"]` where the env gives one, else every action is legal."""

    def __init__(self, env, env_id: str, *, agent_id: bool = False):
        self.env, self.env_id = env, env_id
        self.agent_names = tuple(str(name) for name in env.possible_agents)
        if not self.agent_names:
            raise EnvError(f"env.id {env_id!r}: possible_agents is empty")
        self._slot = {name: i for i, name in enumerate(env.possible_agents)}
        sizes, actions = [], []
        for name in env.possible_agents:
            space = env.observation_space(name)
            if not isinstance(space, gym.spaces.Box):
                raise EnvError(f"env.id {env_id!r}: agent {name!r} has observation space {space}, not a Box")
            sizes.append(int(np.prod(space.shape)))
            actions.append(action_spec_of(env.action_space(name), env_id))
        if any(a != actions[0] for a in actions):
            raise EnvError(f"env.id {env_id!r}: the agents' action spaces differ ("
                           + ", ".join(f"{n}: {env.action_space(n)}" for n in env.possible_agents)
                           + "); one shared network needs one action space")
        self.sizes = sizes
        self.width = max(sizes)
        self.id_features = len(self.agent_names) if agent_id else 0
        self.spec = EnvSpec((self.width + self.id_features,), actions[0], "float32")
        self._all_legal = np.ones(legal_size(self.spec), bool)
        self._live: set[str] = set()

    def _timestep(self, name: str, obs, info, reward: float = 0.0, terminated: bool = False,
                  truncated: bool = False) -> TimeStep:
        slot = self._slot[name]
        try:
            flat = np.asarray(obs, np.float32).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise EnvError(f"env.id {self.env_id!r}: agent {name!r}: observation that is not an array of numbers: "
                           f"{exc}") from None
        if flat.size != self.sizes[slot]:
            raise EnvError(f"env.id {self.env_id!r}: agent {name!r}: observation of {flat.size} values, expected "
                           f"{self.sizes[slot]}")
        if not np.isfinite(flat).all():
            raise EnvError(f"env.id {self.env_id!r}: agent {name!r}: observation with NaN or infinite values")
        padded = np.zeros(self.spec.obs_shape, np.float32)
        padded[:flat.size] = flat
        if self.id_features:
            padded[self.width + slot] = 1.0
        mask = info.get("action_mask") if isinstance(info, dict) else None
        legal = self._all_legal if mask is None else check_legal(mask, self.spec, self.env_id)
        return TimeStep(padded, legal, reward=reward, terminated=terminated, truncated=truncated)

    def _call(self, method: str, *args, **kwargs):
        """Returns the env's `method(...)`; raises EnvError naming the env for whatever the env's own code raises."""
        try:
            return getattr(self.env, method)(*args, **kwargs)
        except Exception as exc:
            raise EnvError(f"env.id {self.env_id!r}: {method} raised {type(exc).__name__}: {exc}") from exc

    def _known(self, names) -> list[str]:
        names = [str(n) for n in names]
        unknown = [n for n in names if n not in self._slot]
        if unknown:
            raise EnvError(f"env.id {self.env_id!r}: agents {unknown} are not among possible_agents "
                           f"{list(self.agent_names)}")
        return names

    def _present(self, observations) -> list[str]:
        present = self._known(self.env.agents)
        missing = [n for n in present if n not in observations]
        if missing:
            raise EnvError(f"env.id {self.env_id!r}: no observation for agents {missing}")
        return present

    def reset(self, seed: int | None = None) -> dict[int, TimeStep]:
        observations, infos = self._call("reset", seed=seed)
        present = self._present(observations)
        if not present:
            raise EnvError(f"env.id {self.env_id!r}: reset() left no agent in the environment")
        self._live = set(present)
        return {self._slot[n]: self._timestep(n, observations[n], infos.get(n)) for n in present}

    def step(self, actions: dict[int, np.ndarray]) -> AgentSteps:
        names = {self.agent_names[slot]: action for slot, action in actions.items()}
        if set(names) != self._live:
            raise EnvError(f"env.id {self.env_id!r}: a step needs an action for every agent present "
                           f"({sorted(self._live)}), got {sorted(names)}")
        native = {n: native_action(self.spec.action, a, self.env.action_space(n).dtype) for n, a in names.items()}
        observations, rewards, terminations, truncations, infos = self._call("step", native)
        present = set(self._known(self.env.agents))
        acted = {}
        for name in names:
            terminated, truncated = bool(terminations.get(name, False)), bool(truncations.get(name, False))
            if name not in present and not (terminated or truncated):
                terminated = True  # it left without a flag: nothing more follows for it
            if name not in observations:
                raise EnvError(f"env.id {self.env_id!r}: step() gave no observation for agent {name!r}")
            reward = check_reward(rewards.get(name, 0.0), self.env_id)
            acted[self._slot[name]] = self._timestep(name, observations[name], infos.get(name), reward, terminated,
                                                     truncated)
            if terminated or truncated:
                present.discard(name)
        joined_names = [n for n in self.env.agents if n in present and n not in names]
        missing = [n for n in joined_names if n not in observations]
        if missing:
            raise EnvError(f"env.id {self.env_id!r}: no observation for the agents that joined: {missing}")
        joined = {self._slot[n]: self._timestep(n, observations[n], infos.get(n)) for n in joined_names}
        self._live = present
        return AgentSteps(acted, joined)

    def game(self) -> None:
        return None

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()
