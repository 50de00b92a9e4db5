"""MiniGrid (the `minigrid` package; `env.id` `MiniGrid-...` or `BabyAI-...`) behind
`zenzero.envs.base.Env`, with observations MuZero can model.

MiniGrid shows the agent a 7x7 view in front of it as a dict: a symbolic `image` (object, colour, state
per cell), the agent's `direction` and a `mission` string. `env.minigrid_obs` picks what the networks see:

- `symbolic` (the default): the view one-hot encoded as planes [24, 7, 7] uint8: 11 object types, 6
  colours, 3 door states, and 4 planes for the direction (the one that is set is all on). Planes hold 0 or
  255, the image convention that the networks read as 0 or 1 (`zenzero.models.parts.as_float`), so that
  they travel and are stored as uint8;
- `image`: the same view rendered as RGB pixels [3, 56, 56] uint8 (MiniGrid's `RGBImgPartialObsWrapper`,
  8 pixels a tile), for the ResNet.

`env.minigrid_actions` names the actions the agent may play (the others are masked as illegal, so no
search expands them): MiniGrid gives every world the same seven, and in the navigation worlds (Empty,
FourRooms) four of them (pickup, drop, toggle, done) change nothing.

The mission string is left out (every id configured here has one mission). The reward is MiniGrid's: 1 -
0.9 * steps / max_steps on reaching the goal, else 0; `env.kwargs: {max_steps: N}` sets the episode's limit
(the LightZero paper's: 300), which ends it as truncated.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs.base import EnvError, TimeStep, action_spec_of, check_reward
from zenzero.specs import EnvSpec

OBSERVATIONS = ("symbolic", "image")
_TILE = 8  # pixels per cell in the image observation


def _legal_mask(allowed: list, names: list[str]) -> np.ndarray:
    """The legal mask over MiniGrid's actions `names` of `env.minigrid_actions` (all of them when it is empty)."""
    unknown = [a for a in allowed if a not in names]
    if unknown:
        raise EnvError(f"env.minigrid_actions: {', '.join(map(repr, unknown))} not among MiniGrid's actions "
                       f"({', '.join(names)})")
    return np.isin(names, allowed or names)


class MiniGridEnv:
    """A MiniGrid env behind `Env` (see the module's doc)."""

    def __init__(self, config: EnvConfig, **kwargs):
        try:
            import minigrid  # noqa: F401  (the ids register on import)
            from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX, STATE_TO_IDX
            from minigrid.wrappers import RGBImgPartialObsWrapper
        except ImportError:
            raise EnvError(f"env.id {config.id!r}: MiniGrid needs minigrid: pip install 'zenzero[minigrid]'") from None
        if config.minigrid_obs not in OBSERVATIONS:
            raise EnvError(f"env.minigrid_obs: expected one of {', '.join(OBSERVATIONS)}, got {config.minigrid_obs!r}")
        self.env_id = config.id
        kwargs.setdefault("render_mode", "rgb_array")
        env = gym.make(config.id, **kwargs)
        self.image = config.minigrid_obs == "image"
        if self.image:
            env = RGBImgPartialObsWrapper(env, tile_size=_TILE)
        self.env = env
        view = env.observation_space["image"].shape  # [H, W, 3]
        self.sizes = (len(OBJECT_TO_IDX), len(COLOR_TO_IDX), len(STATE_TO_IDX))
        shape = (3, view[0], view[1]) if self.image else (sum(self.sizes) + 4, view[0], view[1])
        self.spec = EnvSpec(shape, action_spec_of(env.action_space, config.id), "uint8")
        self.legal = _legal_mask(config.minigrid_actions, [a.name for a in env.unwrapped.actions])
        self._rows, self._cols = np.indices(view[:2])  # the cells of the view, for the one-hot planes

    def _obs(self, raw: dict) -> np.ndarray:
        image = np.asarray(raw["image"])
        if self.image:
            return np.ascontiguousarray(np.moveaxis(image, -1, 0)).astype(np.uint8)
        planes = np.zeros(self.spec.obs_shape, np.uint8)
        offset = 0
        for channel, size in enumerate(self.sizes):
            index = image[:, :, channel].astype(np.int64)
            if index.min() < 0 or index.max() >= size:
                raise EnvError(f"env.id {self.env_id!r}: symbolic observation channel {channel} holds {index.max()}, "
                               f"outside its {size} values")
            planes[offset + index, self._rows, self._cols] = 255
            offset += size
        direction = int(raw["direction"])
        if not 0 <= direction < 4:
            raise EnvError(f"env.id {self.env_id!r}: direction {direction} outside 0..3")
        planes[offset + direction] = 255
        return planes

    def reset(self, seed: int | None = None) -> TimeStep:
        raw, _ = self.env.reset(seed=seed)
        return TimeStep(self._obs(raw), self.legal)

    def step(self, action: np.ndarray) -> TimeStep:
        raw, reward, terminated, truncated, _ = self.env.step(int(action))
        return TimeStep(self._obs(raw), self.legal, reward=check_reward(reward, self.env_id),
                        terminated=bool(terminated), truncated=bool(truncated) and not terminated)

    def game(self) -> None:
        return None

    def render(self) -> np.ndarray:
        return self.env.render()

    def close(self) -> None:
        self.env.close()
