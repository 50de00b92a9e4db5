"""Exploration: the temperature schedule, epsilon-greedy, RND's intrinsic reward in the targets, and MiniGrid."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from zenzero.acting.exploration import (
    epsilon_at,
    epsilon_greedy,
    temperature_at,
    temperature_schedule,
    unreached_temperatures,
)
from zenzero.algorithms import data_spec, make_agent, make_trainer
from zenzero.bus.messages import NEXT_OBS, Batch, MessageError
from zenzero.config import ConfigError, load_config
from zenzero.envs.base import EnvError
from zenzero.envs.batch import EnvBatch, Observations
from zenzero.envs.factory import env_spec, make_env
from zenzero.learning.rnd import IntrinsicReward, add_to_targets, min_max
from zenzero.models.registry import configure_torch, make_inference_model
from zenzero.replay.replay import Replay
from zenzero.specs import ONE_PLAYER, ActionSpec, DataSpec, EnvSpec
from zenzero.testing.fakes import segment

EMPTY = "configs/minigrid/empty8x8_muzero.yaml"
INTRINSIC = "configs/minigrid/empty8x8_intrinsic.yaml"


# acting


def test_paper_temperature_schedule_at_its_boundaries():
    algo = load_config(None, ["algorithm.temperature_decay_steps=1000"]).algorithm
    schedule = temperature_schedule(algo)
    steps = (0, 499, 500, 749, 750, 10**6)
    assert [temperature_at(schedule, s) for s in steps] == [1.0, 1.0, 0.5, 0.5, 0.25, 0.25]
    fixed = load_config(None, ["algorithm.temperature_schedule=[[0, 1.0]]"]).algorithm
    assert {temperature_at(temperature_schedule(fixed), s) for s in steps} == {1.0}


def test_a_budget_that_ends_before_the_schedule_lowers_the_temperature_is_named():
    # 90,000 env steps x 16 / 512 = 2,812 learner steps: the schedule's 0.5 and 0.25 come later
    budget = ["run.max_env_steps=90000", "arranger.replay_ratio=16", "learner.batch_size=512",
              "algorithm.temperature_schedule=[[0, 1.0], [2000, 0.5], [100000, 0.25]]"]
    note = unreached_temperatures(load_config(None, budget))
    assert "about 2,812 learner steps" in note and "reach temperature 0.25 (from learner step 100,000);" in note
    assert "0.5 (from" not in note and "play at 1, 0.5;" in note and "temperature_decay_steps=2812" in note
    for reached in ("algorithm.temperature_decay_steps=2812", "algorithm.temperature_schedule=[[0, 0.25]]"):
        assert unreached_temperatures(load_config(None, [*budget[:3], reached])) is None
    assert unreached_temperatures(load_config(None, ["run.max_env_steps=0", *budget[1:]])) is None  # no budget


def test_temperature_decay_and_schedule_are_not_both_set():
    with pytest.raises(ConfigError, match="temperature_decay_steps.*not both"):
        load_config(None, ["algorithm.temperature_decay_steps=1000", "algorithm.temperature_schedule=[[0, 1.0]]"])


def test_epsilon_falls_linearly_to_its_final_value():
    algo = load_config(None, ["algorithm.epsilon=0.05", "algorithm.epsilon_decay_steps=1000"]).algorithm
    assert [epsilon_at(algo, s) for s in (0, 500, 1000, 5000)] == pytest.approx([1.0, 0.525, 0.05, 0.05])
    assert epsilon_at(load_config(None, ["algorithm.epsilon=0.2"]).algorithm, 0) == 0.2


def test_epsilon_greedy_action_frequencies():
    """With probability epsilon a row's action is replaced by a uniformly random legal one: action 0 (the
    search's, illegal for the random draw) stays in 1 - epsilon of the rows, the legal others share the rest
    evenly, the illegal one is never drawn."""
    n, epsilon = 40_000, 0.3
    rng = np.random.default_rng(0)
    actions = np.zeros(n, np.int64)
    legal = np.tile(np.array([False, True, True, False, True]), (n, 1))
    out = epsilon_greedy(rng, actions, legal, ActionSpec("discrete", (), 5), epsilon)
    freq = np.bincount(out, minlength=5) / n
    sigma = np.sqrt(epsilon * (1 - epsilon) / n)
    assert abs(freq[0] - (1 - epsilon)) < 5 * sigma
    assert freq[3] == 0.0
    for a in (1, 2, 4):
        assert abs(freq[a] - epsilon / 3) < 5 * np.sqrt((epsilon / 3) * (1 - epsilon / 3) / n)
    assert epsilon_greedy(rng, actions, legal, ActionSpec("discrete", (), 5), 0.0) is actions
    box = ActionSpec("continuous", (2,), 0, (-1.0, 0.0), (1.0, 2.0))
    moved = epsilon_greedy(rng, np.full((1000, 2), 0.5, np.float32), np.ones((1000, 0), bool), box, 1.0)
    assert ((moved[:, 0] >= -1) & (moved[:, 0] <= 1) & (moved[:, 1] >= 0) & (moved[:, 1] <= 2)).all()
    assert moved.std(axis=0).min() > 0.3  # uniform over the box, not the search's 0.5


def test_agent_explores_with_epsilon_only_when_collecting():
    config = load_config(None, ["algorithm.num_simulations=4", "algorithm.value_support_size=5",
                                "algorithm.reward_support_size=5"])
    action = ActionSpec("discrete", (), 3)
    model = make_inference_model(EnvSpec((4,), action, "float32"), config)
    agent = make_agent(model, config, action, np.random.default_rng(0))
    n = 2000
    legal = np.tile(np.array([True, False, True]), (n, 1))
    obs = Observations(np.zeros((n, 4), np.float32), legal, np.full(n, ONE_PLAYER, np.int8))
    searched = agent.act(obs, temperature=None)
    explored = agent.act(obs, temperature=None, epsilon=1.0)  # evaluating: no epsilon
    assert (explored.actions == searched.actions).all()
    collected = agent.act(obs, temperature=1.0, epsilon=1.0)
    assert not (collected.actions == 1).any()  # never an illegal action
    assert 0.4 < (collected.actions == 0).mean() < 0.6
    assert np.allclose(collected.policy.sum(axis=1), 1.0)  # the search's policy stays the training target


# RND


def test_min_max_normalisation_on_hand_computed_values():
    errors = torch.tensor([[1.0, 3.0, 5.0], [2.0, 9.0, 0.0]])
    weights = torch.tensor([[1.0, 1.0, 1.0], [1.0, 0.0, 0.0]])  # 9 and 0 are past the episode's end
    assert torch.allclose(min_max(errors, weights), torch.tensor([[0.0, 0.5, 1.0], [0.25, 0.0, 0.0]]))
    assert (min_max(torch.full((2, 2), 3.0), torch.ones(2, 2)) == 0).all()
    assert (min_max(errors, torch.zeros(2, 3)) == 0).all()


def test_intrinsic_reward_is_beta_times_the_normalised_error():
    algo = load_config(None, ["algorithm.rnd=true", "algorithm.rnd_weight=0.5"]).algorithm
    torch.manual_seed(0)
    intrinsic = IntrinsicReward((6,), algo)
    obs = torch.randn(4, 3, 6)
    weights = torch.tensor([[1.0, 1.0, 0.0]] * 4)
    with torch.no_grad():  # the rewards are of the predictor and statistics before the step's update
        errors = intrinsic.rnd.errors(obs.reshape(12, 6)).reshape(4, 3)
    rewards, _ = intrinsic.step(obs, weights)
    valid = errors[:, :2]
    expected = 0.5 * (errors - valid.min()) / (valid.max() - valid.min()) * weights
    assert torch.allclose(rewards, expected, atol=1e-6)
    assert rewards.max() == pytest.approx(0.5) and rewards[:, 2].abs().max() == 0


def test_add_to_targets_on_hand_computed_values():
    rewards = torch.tensor([[1.0, 2.0, 4.0]])                            # B = 1, M = 3
    reward_coefficients = torch.tensor([[[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]])  # K = 2: a value prefix
    value_coefficients = torch.tensor([[[1.0, 0.5, 0.0], [0.0, 1.0, 0.5], [0.0, 0.0, 0.0]]])
    target_rewards, target_values, added = add_to_targets(torch.zeros(1, 2), torch.ones(1, 3), rewards,
                                                          reward_coefficients, value_coefficients)
    assert target_rewards.tolist() == [[1.0, 3.0]]
    assert added.tolist() == [[2.0, 4.0, 0.0]]
    assert target_values.tolist() == [[3.0, 5.0, 1.0]]


def test_intrinsic_reward_of_an_observation_falls_as_the_predictor_trains_on_it():
    configure_torch()  # as the learner: one thread
    algo = load_config(None, ["algorithm.rnd=true", "algorithm.rnd_learning_rate=0.003"]).algorithm
    torch.manual_seed(1)
    intrinsic = IntrinsicReward((24, 7, 7), algo)
    seen = (torch.rand(32, 1, 24, 7, 7) > 0.8).to(torch.uint8) * 255
    unseen = (torch.rand(32, 24, 7, 7) > 0.8).to(torch.uint8) * 255
    with torch.no_grad():
        before = intrinsic.rnd.errors(seen[:, 0]).mean()
    for _ in range(60):
        intrinsic.step(seen, torch.ones(32, 1))
    with torch.no_grad():
        after, other = intrinsic.rnd.errors(seen[:, 0]).mean(), intrinsic.rnd.errors(unseen).mean()
    assert after < before / 10
    assert other > 3 * after  # novelty: what it has not trained on stays surprising


def _filled_replay(spec: DataSpec, config, segments=6, **replay_kwargs):
    algo, rewards_rng = config.algorithm, np.random.default_rng(3)
    replay = Replay(spec, capacity=10_000, discount=algo.discount, unroll_steps=algo.unroll_steps,
                    td_steps=algo.td_steps, rng=np.random.default_rng(0), **replay_kwargs)
    for seq in range(segments):
        replay.insert(segment(spec, 30, seq=seq, terminated=seq % 2 == 0,
                              rewards=rewards_rng.random(30).astype(np.float32), rng=np.random.default_rng(seq)))
    return replay


@pytest.mark.parametrize("prefix", [0, 3])
def test_batch_coefficients_reproduce_the_targets_from_the_rewards(prefix):
    """The targets are linear in the rewards: the batch's coefficients times the stored rewards after each
    action give its reward targets (value prefixes too) and the reward part of its value targets."""
    config = load_config(EMPTY, [f"algorithm.value_prefix_horizon={prefix}"])
    spec = data_spec(env_spec(config.env), config)
    replay = _filled_replay(spec, config, value_prefix_horizon=prefix)
    start = np.array([0, 5, 27, 29, 31, 60, 88, 150])
    batch = replay.targets(start, 0, "test", extras=(NEXT_OBS,))
    batch.validate(spec)
    m = config.algorithm.unroll_steps + config.algorithm.td_steps
    assert batch.next_obs.shape == (len(start), m, *spec.env.obs_shape)
    end = replay.end[start][:, None]
    rows = start[:, None] + np.arange(m)
    rewards = np.where(rows < end, replay.rewards[np.minimum(rows, end)], 0.0)
    assert (batch.next_weights == (rows < end)).all()
    assert np.allclose(np.einsum("bkm,bm->bk", batch.reward_coefficients, rewards), batch.target_rewards, atol=1e-5)
    partial, _, _ = replay.value_parts(start)
    assert np.allclose(np.einsum("bkm,bm->bk", batch.value_coefficients, rewards), partial, atol=1e-5)
    assert (batch.next_obs == replay.obs[np.minimum(rows + 1, end)]).all()


def test_batch_with_part_of_the_next_obs_extra_is_refused():
    config = load_config(EMPTY)
    spec = data_spec(env_spec(config.env), config)
    batch = _filled_replay(spec, config).targets(np.array([0, 1]), 0, "test", extras=(NEXT_OBS,))
    fields = {name: getattr(batch, name) for name in batch.__dataclass_fields__ if name != "KIND"}
    with pytest.raises(MessageError, match="give all four or none"):
        Batch(**{**fields, "value_coefficients": None}).validate(spec)
    with pytest.raises(MessageError, match="next_obs"):
        Batch(**{**fields, "next_obs": batch.next_obs[:, :3]}).validate(spec)


def test_trainer_with_rnd_adds_intrinsic_rewards_and_never_changes_the_target_network():
    configure_torch()
    config = load_config(INTRINSIC, ["learner.batch_size=32"])
    spec = data_spec(env_spec(config.env), config)
    trainer = make_trainer(spec, config, seed=0)
    assert NEXT_OBS in trainer.extras
    target = {k: v.clone() for k, v in trainer.intrinsic.rnd.target.state_dict().items()}
    predictor = {k: v.clone() for k, v in trainer.intrinsic.rnd.predictor.state_dict().items()}
    replay = _filled_replay(spec, config)
    for i in range(5):
        metrics, _ = trainer.train_step(replay.sample(32, i, "test", extras=trainer.extras))
    assert 0 < metrics["intrinsic_reward_mean"] <= config.algorithm.rnd_weight
    assert metrics["intrinsic_return"] > 0 and metrics["rnd_loss"] > 0
    for k, v in trainer.intrinsic.rnd.target.state_dict().items():
        assert torch.equal(v, target[k]), k
    assert any(not torch.equal(v, predictor[k]) for k, v in trainer.intrinsic.rnd.predictor.state_dict().items())
    # a checkpoint carries RND; one without it does not fit a trainer with it
    restored = make_trainer(spec, config, seed=1)
    restored.load_state(trainer.state())
    for k, v in restored.intrinsic.rnd.state_dict().items():
        assert torch.equal(v, trainer.intrinsic.rnd.state_dict()[k]), k
    plain = make_trainer(spec, load_config(EMPTY, ["learner.batch_size=32"]), seed=0)
    with pytest.raises(ValueError, match="no RND state"):
        restored.load_state(plain.state())


# MiniGrid


def test_minigrid_symbolic_observations_and_reward():
    """Empty-8x8: the agent starts at (1, 1) facing right and the goal is at (6, 6): five steps forward, a
    right turn and five more reach it in 11 steps, for MiniGrid's reward 1 - 0.9 * 11 / 300."""
    config = load_config(EMPTY)
    env = make_env(config.env)
    assert env.spec.obs_shape == (24, 7, 7) and env.spec.obs_dtype == "uint8" and env.spec.num_actions == 7
    first = env.reset(seed=0)
    planes = first.obs > 0
    assert set(np.unique(first.obs)) <= {0, 255}
    for lo, hi in ((0, 11), (11, 17), (17, 20), (20, 24)):  # one object, colour, state and direction per cell
        assert (planes[lo:hi].sum(axis=0) == 1).all()
    assert planes[20].all()  # facing right (direction 0)
    forward, right = 2, 1
    path = [forward] * 5 + [right] + [forward] * 5
    for i, action in enumerate(path):
        step = env.step(np.int64(action))
        assert step.terminated == (i == len(path) - 1)
    assert step.reward == pytest.approx(1 - 0.9 * 11 / 300)
    assert not step.truncated
    env.close()


def test_minigrid_actions_masks_the_others_and_the_agent_never_plays_them():
    config = load_config(EMPTY, ["env.minigrid_actions=[left, right, forward]", "algorithm.num_simulations=8"])
    env = make_env(config.env)
    navigation = np.array([True, True, True, False, False, False, False])
    assert env.spec.num_actions == 7 and (env.reset(seed=0).legal == navigation).all()
    assert (env.step(np.int64(2)).legal == navigation).all()
    env.close()
    spec = env.spec
    agent = make_agent(make_inference_model(spec, config), config, spec.action, np.random.default_rng(0))
    batch = EnvBatch.make(config.env, 32, seed=0)
    obs = batch.observe()
    batch.close()
    assert (obs.legal == navigation).all()
    played = agent.act(obs, temperature=1.0, epsilon=0.5).actions  # an untrained network: a uniform prior
    assert set(played.tolist()) == {0, 1, 2}
    assert (agent.act(obs, temperature=None).actions < 3).all()
    assert (make_env(load_config(EMPTY, ["env.minigrid_actions=[]"]).env).reset(seed=0).legal).all()  # empty: all seven
    with pytest.raises(EnvError, match="'jump' not among MiniGrid's actions"):
        make_env(load_config(EMPTY, ["env.minigrid_actions=[forward, jump]"]).env)


def test_minigrid_truncates_at_max_steps_and_has_an_image_option():
    config = load_config(EMPTY, ["env.kwargs={max_steps: 7}"])
    env = make_env(config.env)
    env.reset(seed=0)
    steps = [env.step(np.int64(0)) for _ in range(7)]  # turning left on the spot never reaches the goal
    assert [s.truncated for s in steps] == [False] * 6 + [True] and not any(s.terminated for s in steps)
    image = make_env(load_config(EMPTY, ["env.minigrid_obs=image"]).env)
    obs = image.reset(seed=0).obs
    assert image.spec.obs_shape == (3, 56, 56) and obs.shape == (3, 56, 56) and obs.dtype == np.uint8
    assert obs.max() > 0


@pytest.mark.parametrize("config", ["configs/minigrid/fourrooms_intrinsic.yaml",
                                    "configs/minigrid/doorkey8x8_intrinsic.yaml",
                                    "configs/minigrid/keycorridor_s3r3_intrinsic.yaml"])
def test_minigrid_configs_make_their_envs(config):
    loaded = load_config(config)
    assert loaded.algorithm.rnd and loaded.env.kwargs["max_steps"] == 300
    env = make_env(loaded.env)
    assert env.spec.obs_shape == (24, 7, 7)
    env.close()


@pytest.mark.parametrize("network", ["mlp", "resnet"])
def test_zero_init_heads_start_with_a_uniform_policy_and_zero_values_and_rewards(network):
    from zenzero.models.registry import make_model
    from zenzero.models.support import support_to_scalar

    overrides = [f"algorithm.network={network}", "algorithm.zero_init_heads=true", "algorithm.channels=8",
                 "algorithm.downsample=false", "algorithm.value_prefix_horizon=0"]
    config = load_config(EMPTY, overrides)
    net = make_model(env_spec(config.env), config, seed=1)
    obs = torch.from_numpy(make_env(config.env).reset(seed=0).obs[None])
    with torch.no_grad():
        out = net.initial(obs)
        step = net.recurrent(out.latent, torch.tensor([0]))
    assert torch.allclose(torch.softmax(out.policy_logits, -1), torch.full((1, 7), 1 / 7))
    assert support_to_scalar(out.value_logits, net.value_support).abs().item() < 1e-4
    assert support_to_scalar(step.reward_logits, net.reward_support).abs().item() < 1e-4
