"""Image environments: Atari through `ale-py` with the literature's preprocessing, and MinAtar.

Both give uint8 frames [C, H, W] (the networks read them as floats in [0, 1]; frames travel on the bus as
uint8) with `env.frame_stack` frames stacked along the channels, oldest first.

- **Atari** (`env.id` `ALE/<Game>-v5`, or a `<Game>NoFrameskip-v4` id): the ROMs ship with `ale-py`.
  gymnasium's `AtariPreprocessing` repeats each action `env.frame_skip` times (max-pooling the last two
  frames), resizes to `env.screen_size` square (96 in MuZero and EfficientZero, 64 in LightZero), grey or
  RGB (`env.grayscale`), and starts episodes with up to `env.noop_max` no-ops; in training, rewards are
  clipped to their sign (`env.clip_rewards`) and a lost life ends the episode (`env.episode_life`); the
  evaluator plays whole games and reports raw scores. Sticky actions are ALE v5's default (0.25); the
  papers' setting is `env.kwargs: {repeat_action_probability: 0.0}`.
- **MinAtar** (`env.id` `MinAtar/<game>`, game one of asterix, breakout, freeway, seaquest,
  space_invaders): 10x10 frames of a few channels (0 or 255), the game's minimal action set, sticky
  actions 0.1 and difficulty ramping as MinAtar's defaults (`env.kwargs` `sticky_action_prob`,
  `difficulty_ramping`).
"""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np

from zenzero.config import EnvConfig
from zenzero.envs.base import EnvError, TimeStep
from zenzero.specs import ActionSpec, EnvSpec

MINATAR_GAMES = ("asterix", "breakout", "freeway", "seaquest", "space_invaders")


def is_atari(env_id: str) -> bool:
    return env_id.startswith("ALE/") or env_id.endswith("NoFrameskip-v4")


def is_minatar(env_id: str) -> bool:
    return env_id.startswith("MinAtar/")


def make_atari(config: EnvConfig, training: bool, **kwargs) -> gym.Env:
    """Returns the gymnasium Atari env of `env.id` with the preprocessing of the module's doc."""
    try:
        import ale_py  # the ALE/ ids register on import
    except ImportError:
        raise EnvError(f"env.id {config.id!r}: Atari needs ale-py: pip install 'zenzero[atari]'") from None
    gym.register_envs(ale_py)
    env = gym.make(config.id, frameskip=1, **kwargs)
    env = gym.wrappers.AtariPreprocessing(
        env, noop_max=config.noop_max, frame_skip=config.frame_skip, screen_size=config.screen_size,
        terminal_on_life_loss=training and config.episode_life, grayscale_obs=config.grayscale)
    if training and config.clip_rewards:
        env = gym.wrappers.TransformReward(env, lambda r: float(np.sign(r)))
    env = gym.wrappers.FrameStackObservation(env, config.frame_stack)
    if not config.grayscale:  # [stack, H, W, 3] -> [3 stack, H, W]
        size = config.screen_size
        space = gym.spaces.Box(0, 255, (3 * config.frame_stack, size, size), np.uint8)
        env = gym.wrappers.TransformObservation(
            env, lambda obs: np.ascontiguousarray(np.moveaxis(obs, -1, 1).reshape(space.shape)), space)
    return env


class MinAtarEnv:
    """A MinAtar game behind `zenzero.envs.base.Env`: frames [C * frame_stack, 10, 10] uint8 (0 or 255),
    the game's minimal actions."""

    def __init__(self, config: EnvConfig, **kwargs):
        try:
            from minatar import Environment
        except ImportError:
            raise EnvError(f"env.id {config.id!r}: MinAtar needs minatar: pip install 'zenzero[minatar]'") from None

        game = config.id.split("/", 1)[1]
        if game not in MINATAR_GAMES:
            raise ValueError(f"unknown MinAtar game {game!r} (known: {', '.join(MINATAR_GAMES)})")
        kwargs.pop("render_mode", None)  # MinAtar draws with matplotlib, not into arrays
        self.env = Environment(game, **kwargs)
        self.actions = list(self.env.minimal_action_set())
        self.stack = config.frame_stack
        h, w, c = self.env.state_shape()
        self.spec = EnvSpec((c * self.stack, h, w), ActionSpec("discrete", (), len(self.actions)), "uint8")
        self.frames: deque[np.ndarray] = deque(maxlen=self.stack)
        self.legal = np.ones(len(self.actions), bool)

    def _frame(self) -> np.ndarray:
        return np.moveaxis(self.env.state(), -1, 0).astype(np.uint8) * 255

    def _obs(self) -> np.ndarray:
        return np.concatenate(list(self.frames), axis=0)

    def reset(self, seed: int | None = None) -> TimeStep:
        if seed is not None:
            self.env.seed(seed)
        self.env.reset()
        frame = self._frame()
        for _ in range(self.stack):
            self.frames.append(frame)
        return TimeStep(self._obs(), self.legal)

    def step(self, action: np.ndarray) -> TimeStep:
        reward, terminal = self.env.act(self.actions[int(action)])
        self.frames.append(self._frame())
        return TimeStep(self._obs(), self.legal, reward=float(reward), terminated=bool(terminal))

    def game(self) -> None:
        return None

    def render(self) -> np.ndarray:
        """Returns the frame as [H, W, 3] uint8: each channel's cells in its own colour."""
        state = self.env.state()
        colours = np.array([[230, 80, 60], [60, 160, 230], [240, 200, 50], [90, 200, 90], [200, 90, 200],
                            [240, 140, 40], [120, 120, 240], [200, 200, 200], [100, 220, 200], [220, 120, 150]],
                           np.uint8)
        image = np.zeros((*state.shape[:2], 3), np.uint8)
        for c in range(state.shape[2]):
            image[state[:, :, c]] = colours[c % len(colours)]
        return image.repeat(16, axis=0).repeat(16, axis=1)

    def close(self) -> None:
        pass
