"""An environment with Atari-sized observations (4 x 96 x 96) for the arranger bench; it is never stepped."""

import gymnasium as gym
import numpy as np


class Sized(gym.Env):
    observation_space = gym.spaces.Box(0.0, 1.0, (4, 96, 96), np.float32)
    action_space = gym.spaces.Discrete(2)
