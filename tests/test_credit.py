"""Difference rewards (zenzero.envs.credit, env.training_reward: difference) on the real MPE worlds: the
values against hand-computed ones, agent i's moves ranked as the team reward ranks them, the evaluator on
the env's own rewards, and configs that ask for a split where there is none."""

from __future__ import annotations

import numpy as np
import pytest

from zenzero.config import ConfigError, EnvConfig, load_config
from zenzero.envs.credit import DIFFERENCE_WORLDS, WITHOUT, DifferenceRewards
from zenzero.envs.factory import make_env
from zenzero.envs.multiagent import PettingZooEnv

SPREAD = EnvConfig(id="mpe2.simple_spread_v4", kwargs={"N": 3, "max_cycles": 25, "continuous_actions": False},
                   training_reward="difference")
TAG = EnvConfig(id="mpe2.simple_tag_v4", kwargs={"num_good": 1, "num_adversaries": 3, "num_obstacles": 2,
                                                  "max_cycles": 25, "continuous_actions": False},
                agent_id=True, training_reward="difference")
NOOP = 0


def world_of(env: DifferenceRewards):
    return env.env.env.unwrapped.world


def place(world, agents, landmarks=()):
    """Puts the agents (and landmarks) at the given positions, at rest."""
    for entity, pos in [*zip(world.agents, agents), *zip(world.landmarks, landmarks)]:
        entity.state.p_pos = np.array(pos, np.float64)
        if hasattr(entity.state, "p_vel"):
            entity.state.p_vel = np.zeros(2)


def test_spread_pays_each_agent_how_much_nearer_it_brings_the_team():
    env = make_env(SPREAD)
    assert isinstance(env, DifferenceRewards)
    env.reset(seed=0)
    # agent 0 on landmark 0, agents 1 and 2 both at landmark 1; landmark 2 far from all; no two agents touch
    # but agents 1 and 2, which overlap (a collision each)
    place(world_of(env), agents=[(0.0, 0.0), (1.0, 0.0), (1.05, 0.0)], landmarks=[(0.0, 0.0), (1.0, 0.0), (0.0, 2.0)])
    steps = env.step({0: np.int64(NOOP), 1: np.int64(NOOP), 2: np.int64(NOOP)})
    world = world_of(env)
    pos = np.array([a.state.p_pos for a in world.agents])
    lms = np.array([lm.state.p_pos for lm in world.landmarks])
    d = np.linalg.norm(lms[:, None] - pos[None], axis=-1)                     # [landmark, agent]
    for i in range(3):
        others = np.delete(d, i, axis=1).min(axis=1)
        difference = float((others - d.min(axis=1)).sum())                 # G - G_without_i
        collisions = sum(1 for j in range(3) if j != i and np.linalg.norm(pos[i] - pos[j]) < 0.3)
        assert steps.acted[i].reward == pytest.approx(0.5 * difference - 0.5 * collisions, abs=1e-9)
    # agent 0 alone covers landmark 0 (about 1 nearer than the next agent) and is the nearest to landmark 2;
    # agents 1 and 2 cover landmark 1 together, so neither is paid for it, and each pays its collision
    assert steps.acted[0].reward > 0.5
    assert steps.acted[1].reward == pytest.approx(-0.5, abs=0.05) and steps.acted[2].reward == pytest.approx(-0.5,
                                                                                                            abs=0.05)


def test_spread_ranks_an_agents_moves_as_the_team_reward_does():
    """G_without_0 does not depend on agent 0's move: with the others' moves fixed, agent 0's five moves
    differ in its training reward (the step after, when the move shows) exactly as in the env's reward."""
    env_rewards, train_rewards = [], []
    for move in range(5):
        training, plain = make_env(SPREAD), make_env(SPREAD, training=False)
        assert isinstance(plain, PettingZooEnv) and not isinstance(plain, DifferenceRewards)
        for env in (training, plain):
            env.reset(seed=7)
            place(env.env.unwrapped.world if env is plain else world_of(env),
                  agents=[(0.0, 0.0), (0.8, 0.0), (0.0, 0.8)],                # apart: no collisions
                  landmarks=[(0.2, 0.1), (0.8, 0.3), (0.3, 0.9)])              # each agent nearest to one
        for env, rewards in ((plain, env_rewards), (training, train_rewards)):
            # MPE moves an agent by the velocity it had: a move shows in the positions one step later
            env.step({0: np.int64(move), 1: np.int64(2), 2: np.int64(4)})
            rewards.append(env.step({0: np.int64(NOOP), 1: np.int64(2), 2: np.int64(4)}).acted[0].reward)
    env_gaps, train_gaps = np.diff(env_rewards), np.diff(train_rewards)
    assert np.abs(env_gaps).max() > 1e-3                                   # the moves do differ
    np.testing.assert_allclose(train_gaps, env_gaps, atol=1e-9)
    assert not np.allclose(train_rewards, env_rewards)                     # and the others' part is gone


def test_tag_pays_an_adversary_for_its_own_catches_and_leaves_the_good_agent_as_it_is():
    training, plain = make_env(TAG), make_env(TAG, training=False)
    names = training.agent_names
    assert names == ("adversary_0", "adversary_1", "adversary_2", "agent_0")
    for env in (training, plain):
        env.reset(seed=0)
        world = env.env.unwrapped.world if env is plain else world_of(env)
        # adversary 1 on the good agent; the others far from it and from each other; obstacles out of the way
        place(world, agents=[(-0.6, -0.6), (0.5, 0.5), (-0.6, 0.6), (0.55, 0.5)], landmarks=[(0.0, -0.9), (-0.9, 0.0)])
    noop = {slot: np.int64(NOOP) for slot in range(4)}
    paid, env_paid = training.step(dict(noop)).acted, plain.step(dict(noop)).acted
    assert [env_paid[s].reward for s in range(3)] == [10.0, 10.0, 10.0]    # the env pays every adversary
    assert [paid[s].reward for s in range(3)] == [0.0, 10.0, 0.0]          # the split: the catcher alone
    assert paid[3].reward == env_paid[3].reward < 0                        # the good agent's own, unchanged


def test_a_split_is_refused_where_there_is_no_team_reward_to_split():
    from zenzero.cli import check_run_config

    with pytest.raises(ConfigError, match="env.training_reward: difference .* 'CartPole-v0'"):
        check_run_config(load_config(None, ["env.training_reward=difference"]))
    with pytest.raises(ConfigError, match="env.training_reward"):
        load_config("configs/mpe/simple_spread_muzero.yaml", ["env.training_reward=shared"])


def test_the_spread_config_trains_on_the_split_and_evaluates_on_the_env():
    config = load_config("configs/mpe/simple_spread_muzero.yaml")
    assert config.env.training_reward == "difference"
    assert isinstance(make_env(config.env), DifferenceRewards)
    assert not isinstance(make_env(config.env, training=False), DifferenceRewards)


def test_every_world_the_config_accepts_has_a_split():
    assert DIFFERENCE_WORLDS == tuple(WITHOUT) and len(DIFFERENCE_WORLDS) == 2
