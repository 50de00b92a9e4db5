"""An environment with Atari-sized observations (4 x 96 x 96 uint8 frames) for the arranger bench; it is never
stepped."""

import gymnasium as gym
import numpy as np


class Sized(gym.Env):
    observation_space = gym.spaces.Box(0, 255, (4, 96, 96), np.uint8)
    action_space = gym.spaces.Discrete(2)
