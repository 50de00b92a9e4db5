"""What every layer agrees on about a run's arrays: an environment's observations, actions and players
(`EnvSpec`, `ActionSpec`), and what the run's messages carry (`DataSpec`).

The lowest layer of the package (it imports numpy alone): the env adapters make an `EnvSpec`
(`zenzero.envs.factory.env_spec`), the table of algorithms the run's `DataSpec`
(`zenzero.algorithms.data_spec`), and the models, the search, the replay and the bus's data schema
(`zenzero.bus.messages`) read them to shape and check arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

OBS_DTYPES = ("float32", "uint8")
ACTION_KINDS = ("discrete", "continuous", "factored")


@dataclass(frozen=True)
class ActionSpec:
    """The actions of an environment.

    discrete    one index in [0, num_actions): shape (), int64 (gymnasium Discrete)
    continuous  a vector of `shape` float32 inside [low, high] per dimension (gymnasium Box)
    factored    one index per dimension, each in [0, num_actions): shape (D,), int64 (MultiDiscrete with
                equal sizes, or a Box discretised into bins)
    num_actions discrete: the number of actions; factored: the bins per dimension; continuous: 0
    """

    kind: str = "discrete"
    shape: tuple[int, ...] = ()
    num_actions: int = 0
    low: tuple[float, ...] = ()
    high: tuple[float, ...] = ()

    def __post_init__(self):
        if self.kind not in ACTION_KINDS:
            raise ValueError(f"kind: expected one of {', '.join(ACTION_KINDS)}, got {self.kind!r}")
        if self.kind == "discrete" and (self.shape != () or self.num_actions < 1):
            raise ValueError(f"a discrete action space needs shape () and num_actions >= 1, got {self.shape} "
                             f"and {self.num_actions}")
        if self.kind != "discrete" and (len(self.shape) != 1 or self.shape[0] < 1):
            raise ValueError(f"a {self.kind} action space needs a shape (D,) with D >= 1, got {self.shape}")
        if self.kind == "factored" and self.num_actions < 1:
            raise ValueError(f"a factored action space needs num_actions (bins) >= 1, got {self.num_actions}")
        if self.kind == "continuous" and not (len(self.low) == len(self.high) == self.shape[0]):
            raise ValueError(f"a continuous action space needs low and high of {self.shape[0]} values each")

    @property
    def dtype(self) -> str:
        """Returns the dtype of actions in segments and batches: int64 indices, or float32 vectors."""
        return "float32" if self.kind == "continuous" else "int64"

    @property
    def is_discrete(self) -> bool:
        return self.kind == "discrete"

    def random(self, rng: np.random.Generator, size: tuple[int, ...]) -> np.ndarray:
        """Returns uniformly random actions [*size, *shape] (what the replay puts past an episode's end)."""
        if self.kind == "continuous":
            low, high = np.asarray(self.low, np.float32), np.asarray(self.high, np.float32)
            return (low + (high - low) * rng.random((*size, *self.shape))).astype(np.float32)
        return rng.integers(0, self.num_actions, size=(*size, *self.shape), dtype=np.int64)

    def contains(self, actions: np.ndarray) -> np.ndarray:
        """Returns, per action of `actions` [..., *shape], whether it is inside the space [...]."""
        actions = np.asarray(actions)
        axes = tuple(range(actions.ndim - len(self.shape), actions.ndim))
        if self.kind == "continuous":
            inside = (actions >= np.asarray(self.low)) & (actions <= np.asarray(self.high))
        else:
            inside = (actions >= 0) & (actions < self.num_actions)
        return inside.all(axis=axes) if axes else inside


@dataclass(frozen=True)
class EnvSpec:
    """An environment's observations, actions and players.

    obs_shape   one observation's shape
    obs_dtype   "float32", or "uint8" for image observations (4x smaller in replay and on the bus; the
                models scale them to [0, 1])
    action      the action space (`ActionSpec`)
    num_players 1, or 2 for board games: the player to move is recorded at every position
    num_chance_outcomes  C > 0 where the env exposes the outcome of chance after each action (its
                TimeStep.chance, in [0, C)), else 0
    """

    obs_shape: tuple[int, ...]
    action: ActionSpec
    obs_dtype: str = "float32"
    num_players: int = 1
    num_chance_outcomes: int = 0

    def __post_init__(self):
        if self.obs_dtype not in OBS_DTYPES:
            raise ValueError(f"obs_dtype: expected one of {', '.join(OBS_DTYPES)}, got {self.obs_dtype!r}")
        if self.num_players not in (1, 2):
            raise ValueError(f"num_players: expected 1 or 2, got {self.num_players}")

    @property
    def num_actions(self) -> int:
        """Returns the number of discrete actions (bins per dimension for factored actions, 0 for continuous)."""
        return self.action.num_actions

    @classmethod
    def discrete(cls, obs_shape: tuple[int, ...], num_actions: int, obs_dtype: str = "float32",
                 num_players: int = 1) -> "EnvSpec":
        """Returns the spec of an environment with `num_actions` discrete actions."""
        return cls(tuple(obs_shape), ActionSpec("discrete", (), num_actions), obs_dtype, num_players)


# to_play, one convention everywhere (segments, replay, batches, the search): the index of the player to
# move in a two-player game, and ONE_PLAYER in a one-player environment
ONE_PLAYER = -1


@dataclass(frozen=True)
class DataSpec:
    """What receivers need to validate the arrays of a run's messages (`zenzero.algorithms.data_spec` gives
    a run's, from the entry of its algorithm).

    env          the environment's spec (observations, actions, players, chance outcomes)
    policy_size  P, the width of search policies: the number of actions, or K for sampled search
    num_sampled  K for sampled search (positions carry their K sampled actions), else 0
    """

    env: EnvSpec
    policy_size: int
    num_sampled: int = 0

    @classmethod
    def discrete(cls, obs_shape: tuple[int, ...], num_actions: int, obs_dtype: str = "float32") -> "DataSpec":
        """Returns the spec of a one-player run with `num_actions` discrete actions (for tests and tools)."""
        return cls(EnvSpec.discrete(obs_shape, num_actions, obs_dtype), num_actions)

    @property
    def action(self) -> ActionSpec:
        return self.env.action

    @property
    def legal_size(self) -> int:
        """L, the width of legal masks: the number of discrete actions, 0 for other action spaces."""
        return self.env.num_actions if self.env.action.is_discrete else 0
