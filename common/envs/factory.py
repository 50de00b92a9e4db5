"""`make_env(config)`: the environment of `env.id`, from a table of env kinds (`ENV_KINDS`), the first whose
predicate on `env.id` holds: a game name of `zenzero.games.GAMES`, `2048` (`zenzero.envs.game2048`), a
MinAtar id (`zenzero.envs.images`), a MiniGrid id (`zenzero.envs.minigrid`), `gobigger/<config>`
(`zenzero.envs.gobigger`), an Atari id (`zenzero.envs.images`), a PettingZoo module such as
`mpe2.simple_spread_v4` (`zenzero.envs.multiagent`: many agents), a `module:Class` of your own, or any
gymnasium id. A `module:Class` may be a gymnasium env, a PettingZoo parallel env, or implement `Env` (or
`MultiAgentEnv`) itself (it then has a `spec` attribute).

A new env family is one entry of `ENV_KINDS`: a predicate on `env.id` and a builder
`(config, training, kwargs) -> env`. What a builder returns goes behind `Env` as it needs: an env with an
`EnvSpec` as its `spec` as it is, a PettingZoo parallel env behind `MultiAgentEnv`, a gymnasium env behind
`GymEnv`.
"""

from __future__ import annotations

import functools
import importlib
import logging
import warnings
from typing import TYPE_CHECKING, Callable

import gymnasium as gym

from zenzero.config import EnvConfig
from zenzero.envs import images, multiagent
from zenzero.envs.adapters import GameEnv, GymEnv
from zenzero.envs.base import EnvError
from zenzero.envs.credit import DifferenceRewards
from zenzero.envs.game2048 import Game2048
from zenzero.envs.gobigger import GoBiggerEnv
from zenzero.envs.minigrid import MiniGridEnv
from zenzero.games import GAMES
from zenzero.specs import EnvSpec

if TYPE_CHECKING:
    from zenzero.envs.base import Env
    from zenzero.envs.multiagent import MultiAgentEnv

Builder = Callable[[EnvConfig, bool, dict], object]  # (config, training, constructor kwargs) -> env


def _foreign(build: Builder) -> Builder:
    """Returns `build` for envs whose own code may raise anything: what it raises becomes an EnvError naming
    `env.id`, and the DeprecationWarnings of its making are silenced (gymnasium warns about old versions
    such as -v0)."""

    @functools.wraps(build)
    def guarded(config: EnvConfig, training: bool, kwargs: dict):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            try:
                return build(config, training, kwargs)
            except EnvError:
                raise
            except Exception as exc:  # whatever the env's own code raises
                raise EnvError(f"env.id {config.id!r}: cannot make the environment: {type(exc).__name__}: "
                               f"{exc}") from exc

    return guarded


def _log_mujoco_warnings(env_id: str) -> None:
    """Sends MuJoCo's warnings to this process's log: by default MuJoCo appends them to MUJOCO_LOG.TXT in the
    working directory (gymnasium's HalfCheetah-v5 model uses an attribute that MuJoCo 4 deprecates)."""
    try:
        entry = gym.spec(env_id).entry_point
    except Exception:  # not a registered id
        return
    if isinstance(entry, str) and "mujoco" in entry:
        import mujoco

        mujoco.set_mju_user_warning(lambda text: logging.getLogger("zenzero.envs").warning("MuJoCo: %s", text))


def is_minigrid(env_id: str) -> bool:
    return env_id.startswith(("MiniGrid-", "BabyAI-"))


def is_class_path(env_id: str) -> bool:
    """Returns whether `env.id` is a `module:Class` (a gymnasium id such as `ALE/Pong-v5` has a slash first)."""
    return ":" in env_id and "/" not in env_id.split(":")[0]


def _board_game(config: EnvConfig, training: bool, kwargs: dict):
    return GameEnv(config.id, **kwargs)


def _game2048(config: EnvConfig, training: bool, kwargs: dict):
    try:
        return Game2048(**kwargs)
    except (TypeError, ValueError) as exc:
        raise EnvError(f"env.id '2048': {exc}") from None


@_foreign
def _minatar(config: EnvConfig, training: bool, kwargs: dict):
    return images.MinAtarEnv(config, **kwargs)


@_foreign
def _minigrid(config: EnvConfig, training: bool, kwargs: dict):
    return MiniGridEnv(config, **kwargs)


@_foreign
def _gobigger(config: EnvConfig, training: bool, kwargs: dict):
    return GoBiggerEnv(config, **kwargs)


@_foreign
def _atari(config: EnvConfig, training: bool, kwargs: dict):
    return images.make_atari(config, training, **kwargs)


@_foreign
def _pettingzoo(config: EnvConfig, training: bool, kwargs: dict):
    return multiagent.import_parallel_env(config, **kwargs)


@_foreign
def _class(config: EnvConfig, training: bool, kwargs: dict):
    module_name, _, class_name = config.id.partition(":")
    return getattr(importlib.import_module(module_name), class_name)(**kwargs)


@_foreign
def _gymnasium(config: EnvConfig, training: bool, kwargs: dict):
    _log_mujoco_warnings(config.id)
    return gym.make(config.id, **kwargs)


# (predicate on env.id, builder), first match wins: the order matters where ids could match two kinds
ENV_KINDS: tuple[tuple[Callable[[str], bool], Builder], ...] = (
    (lambda env_id: env_id in GAMES, _board_game),
    (lambda env_id: env_id == "2048", _game2048),
    (images.is_minatar, _minatar),
    (is_minigrid, _minigrid),
    (lambda env_id: env_id.startswith("gobigger/"), _gobigger),
    (images.is_atari, _atari),
    (multiagent.is_pettingzoo_id, _pettingzoo),
    (is_class_path, _class),
    (lambda env_id: True, _gymnasium),  # any gymnasium id
)


def make_env(config: EnvConfig, *, training: bool = True, **kwargs) -> "Env | MultiAgentEnv":
    """Returns a new environment for `env.id` (see the module docstring); `kwargs` go to its constructor
    besides `env.kwargs`. `training` False (the evaluator's) plays whole, unclipped Atari games and the env's own
    rewards of many agents (no `env.training_reward` split)."""
    kwargs = {**config.kwargs, **kwargs}
    build = next(build for matches, build in ENV_KINDS if matches(config.id))
    env = build(config, training, kwargs)
    if isinstance(getattr(env, "spec", None), EnvSpec):
        return env  # implements Env (or MultiAgentEnv) itself
    if multiagent.is_parallel_env(env):
        env = multiagent.PettingZooEnv(env, config.id, agent_id=config.agent_id)
        if training and config.training_reward == "difference":
            env = DifferenceRewards(env, config.id)
        return env
    return GymEnv(env, config.id, config.action_bins)


def env_spec(config: EnvConfig) -> EnvSpec:
    """Returns the spec of the configured environment (made once and closed)."""
    env = make_env(config)
    try:
        return env.spec
    finally:
        env.close()
