"""Env adapters behind one interface, and the one stepping loop."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from zenzero.config import EnvConfig
from zenzero.envs.adapters import GameEnv, GymEnv
from zenzero.envs.base import EnvError
from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import env_spec, make_env
from zenzero.specs import ONE_PLAYER


class Masked(gym.Env):
    """Two steps; action 2 is illegal, as `info["action_mask"]` says; MultiDiscrete actions when `factored`."""

    def __init__(self, factored: bool = False, mask=(1, 1, 0)):
        self.observation_space = gym.spaces.Box(0, 1, (2,), np.float32)
        self.action_space = gym.spaces.MultiDiscrete([3, 3]) if factored else gym.spaces.Discrete(3)
        self.mask, self.t = np.array(mask, np.int8), 0
        self.actions = []

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return np.zeros(2, np.float32), {"action_mask": self.mask}

    def step(self, action):
        self.actions.append(action)
        self.t += 1
        return np.full(2, self.t / 2, np.float32), 1.0, self.t == 2, False, {"action_mask": self.mask}


def test_gymnasium_action_spaces_become_action_specs():
    pendulum = make_env(EnvConfig("Pendulum-v1"))
    assert pendulum.spec.action.kind == "continuous" and pendulum.spec.action.shape == (1,)
    assert pendulum.spec.action.low == (-2.0,) and pendulum.spec.action.high == (2.0,)
    pendulum.reset(seed=0)
    step = pendulum.step(np.array([5.0], np.float32))  # clipped to the bound, not refused
    assert step.obs.shape == (3,) and np.isfinite(step.reward) and step.legal.shape == (0,)
    factored = GymEnv(Masked(factored=True), "masked")
    assert factored.spec.action.kind == "factored" and factored.spec.action.shape == (2,)
    assert factored.spec.num_actions == 3
    assert env_spec(EnvConfig("CartPole-v1")).action.kind == "discrete"


def test_unsupported_spaces_are_refused_with_the_env_named():
    class Dict(Masked):
        def __init__(self):
            super().__init__()
            self.action_space = gym.spaces.Dict({"a": gym.spaces.Discrete(2)})

    with pytest.raises(EnvError, match="env.id 'dict': action space Dict.*not supported"):
        GymEnv(Dict(), "dict")
    with pytest.raises(EnvError, match="cannot make the environment"):
        make_env(EnvConfig("NoSuchEnv-v9"))


def test_legal_masks_come_from_the_env_and_are_checked():
    env = GymEnv(Masked(), "masked")
    assert env.reset().legal.tolist() == [True, True, False] and env.reset().to_play == ONE_PLAYER
    with pytest.raises(EnvError, match="no legal action"):
        GymEnv(Masked(mask=(0, 0, 0)), "masked").reset()
    with pytest.raises(EnvError, match="legal mask of shape"):
        GymEnv(Masked(mask=(1, 1)), "masked").reset()


def test_without_auto_reset_each_env_plays_one_episode():
    envs = [GymEnv(Masked(), "masked") for _ in range(3)]
    batch = EnvBatch(envs, seeds=[0, 1, 2], auto_reset=False)
    first = batch.step(np.array([0, 1, 0]))
    assert first.returns == [] and batch.active.tolist() == [0, 1, 2]
    second = batch.step(np.array([1, 1]), rows=np.array([0, 2]))
    assert second.terminated.all() and second.returns == [2.0, 2.0]
    assert batch.active.tolist() == [1] and batch.returns.tolist() == [2.0, 1.0, 2.0]
    with pytest.raises(EnvError, match="episode has ended"):
        batch.step(np.array([0]), rows=np.array([0]))
    observed = batch.observe(batch.active)
    assert observed.obs.shape == (1, 2) and observed.games is None


def test_with_auto_reset_an_ended_episode_starts_again():
    batch = EnvBatch([GymEnv(Masked(), "masked")], seeds=[0])
    batch.step(np.array([0]))
    step = batch.step(np.array([1]))
    assert step.terminated[0] and step.returns == [2.0]
    assert np.array_equal(step.final.obs[0], [1.0, 1.0])          # the observation the action led to
    assert np.array_equal(batch.observe().obs[0], [0.0, 0.0])     # the next episode's first
    assert batch.returns[0] == 0.0


def test_a_game_gives_the_player_to_move_and_the_winner_its_reward():
    env = GameEnv("tictactoe")
    assert env.spec.num_players == 2 and env.spec.obs_shape == (3, 3, 3)
    batch = EnvBatch([env], seeds=[0])
    players = []
    for action in (0, 3, 1, 4):
        players.append(int(batch.observe().to_play[0]))
        step = batch.step(np.array([action]))
        assert step.rewards[0] == 0.0 and not step.terminated[0]
    assert players == [0, 1, 0, 1]
    legal = batch.observe().legal[0]
    assert not legal[[0, 1, 3, 4]].any() and legal[2]
    step = batch.step(np.array([2]))  # x completes the top row
    assert step.terminated[0] and step.rewards[0] == 1.0 and step.returns == [1.0]
    fresh = GameEnv("tictactoe")
    fresh.reset()
    fresh.step(np.array(0))
    with pytest.raises(EnvError, match=r"action 0 \(a3\) is not legal"):
        fresh.step(np.array(0))


def test_minatar_frames_are_uint8_planes_stacked_oldest_first_with_the_minimal_actions():
    env = make_env(EnvConfig(id="MinAtar/breakout", frame_stack=2))
    assert env.spec.obs_shape == (8, 10, 10) and env.spec.obs_dtype == "uint8" and env.spec.num_actions == 3
    first = env.reset(seed=0).obs
    assert set(np.unique(first)) <= {0, 255} and np.array_equal(first[:4], first[4:])  # the first frame twice
    step = env.step(np.int64(1))
    assert np.array_equal(step.obs[:4], first[4:])  # the newest frame moved back
    assert not np.array_equal(step.obs[4:], first[4:])  # the ball moved
    with pytest.raises(EnvError, match="unknown MinAtar game 'pacman'"):
        make_env(EnvConfig(id="MinAtar/pacman"))


def _play_until(env, done, rng, limit=5000):
    """Plays random actions until done(timestep); returns the timesteps."""
    steps = []
    for _ in range(limit):
        steps.append(env.step(np.int64(rng.integers(env.spec.num_actions))))
        if done(steps[-1]):
            return steps
    raise AssertionError("the condition never held")


def test_atari_frames_are_stacked_grey_or_rgb_squares_of_the_configured_size():
    grey = make_env(EnvConfig(id="ALE/Pong-v5", kwargs={"repeat_action_probability": 0.0}))
    assert grey.spec.obs_shape == (4, 64, 64) and grey.spec.obs_dtype == "uint8" and grey.spec.num_actions == 6
    assert grey.reset(seed=0).obs.shape == (4, 64, 64)
    rgb = make_env(EnvConfig(id="ALE/Pong-v5", grayscale=False, screen_size=96, frame_stack=2))
    obs = rgb.reset(seed=0).obs
    assert rgb.spec.obs_shape == obs.shape == (6, 96, 96)
    assert not np.array_equal(obs[0], obs[1])  # channels are colours of one frame, not copies


def test_atari_training_clips_rewards_and_ends_at_a_lost_life_while_evaluation_plays_whole_scored_games():
    rng = np.random.default_rng(0)
    config = EnvConfig(id="ALE/MsPacman-v5", kwargs={"repeat_action_probability": 0.0})
    train, evaluate = make_env(config), make_env(config, training=False)
    train.reset(seed=0)
    steps = _play_until(train, lambda s: s.terminated, rng)
    assert {s.reward for s in steps} <= {0.0, 1.0} and 1.0 in {s.reward for s in steps}  # dots: 10 -> 1
    assert train.env.unwrapped.ale.lives() > 0  # the episode ended at a lost life, not at game over
    evaluate.reset(seed=0)
    steps = _play_until(evaluate, lambda s: s.terminated, rng, limit=20000)
    assert max(s.reward for s in steps) >= 10.0 and evaluate.env.unwrapped.ale.lives() == 0
