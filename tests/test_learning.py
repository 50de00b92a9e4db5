"""The trainer: the loss is the sum of the enabled terms, and target-network bootstraps are what they say."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from conftest import CARTPOLE

from zenzero.algorithms import make_trainer
from zenzero.bus.messages import BOOTSTRAPS, UNROLL_OBS
from zenzero.config import ConfigError, load_config
from zenzero.learning.augment import augment
from zenzero.learning.losses import (
    BatchTensors,
    ConsistencyLoss,
    EntropyBonus,
    PolicyLoss,
    RewardLoss,
    ValueLoss,
    unroll,
)
from zenzero.models.support import value_transform
from zenzero.replay.replay import Replay
from zenzero.specs import DataSpec
from zenzero.testing.fakes import segment

SPEC = DataSpec.discrete((2,), 3)
FAKE = ["algorithm.network=zenzero.testing.fakes:FakeNetwork", "algorithm.value_support_size=5",
        "algorithm.reward_support_size=2", "algorithm.unroll_steps=2", "algorithm.td_steps=2"]


def _batch(extras=(), seed=0):
    replay = Replay(SPEC, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(seed))
    replay.insert(segment(SPEC, 10, rng=np.random.default_rng(seed)))
    return replay.sample(6, 0, "test", extras=extras)


def test_the_loss_is_the_weighted_sum_of_the_enabled_terms():
    trainer = make_trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.entropy_loss_weight=0.5"]))
    assert [type(t) for t in trainer.terms] == [PolicyLoss, ValueLoss, RewardLoss, EntropyBonus]
    assert trainer.extras == ()
    losses, priorities = trainer.train_step(_batch())
    algo = load_config(CARTPOLE, FAKE).algorithm
    expected = (algo.policy_loss_weight * losses["policy_loss"] + algo.value_loss_weight * losses["value_loss"]
                + algo.reward_loss_weight * losses["reward_loss"] + 0.5 * losses["policy_entropy_loss"])
    assert losses["loss"] == pytest.approx(expected, rel=1e-5)  # importance weights are 1 without priorities
    assert priorities.shape == (6,) and (priorities >= 0).all()
    assert losses["policy_entropy_loss"] < 0  # minus the entropy
    plain = make_trainer(SPEC, load_config(CARTPOLE, FAKE))
    assert "policy_entropy_loss" not in plain.train_step(_batch())[0]  # weight 0: not a term at all


def test_target_network_bootstraps_against_hand_computed_values():
    trainer = make_trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.value_bootstrap=target"]))
    assert trainer.extras == (BOOTSTRAPS,)
    # a target network whose value is 2 on the support for every observation: its value is h^-1(2)
    with torch.no_grad():
        trainer.target_net.value.weight.zero_()
        trainer.target_net.value.bias.copy_(torch.where(torch.arange(11) == 7, 100.0, 0.0))  # bin 7 of [-5, 5] is 2
    v = 7.95235  # h(v) = sqrt(v + 1) - 1 + 0.001 v = 2
    assert float(value_transform(torch.tensor(v))) == pytest.approx(2.0, abs=1e-5)
    batch = _batch(extras=(BOOTSTRAPS,))
    targets = trainer.bootstrapped_values(batch)
    # segment(): rewards 1, discount 0.9, 2 TD steps: inside the episode 1 + 0.9 then 0.81 * v
    inside = batch.bootstrap_discounts > 0.8
    assert inside.any()
    assert np.allclose(targets[inside], 1.9 + 0.81 * v, atol=1e-3)
    assert np.allclose(targets, batch.value_partials + batch.bootstrap_discounts * v, atol=1e-3)
    # the stored search values (0 in segment()) give the partials alone
    assert np.allclose(batch.target_values, batch.value_partials)
    trainer.train_step(batch)  # trains on the recomputed targets
    assert trainer.train_step(batch)[0]["value_target_mean"] == pytest.approx(float(targets[:, 0].mean()), rel=1e-4)


def test_the_target_network_follows_the_network_every_n_steps():
    trainer = make_trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.value_bootstrap=target",
                                                   "learner.target_update_interval=3"]))
    batch = _batch(extras=(BOOTSTRAPS,))

    def same() -> bool:
        return all(torch.equal(a, b) for a, b in zip(trainer.net.state_dict().values(),
                                                     trainer.target_net.state_dict().values()))

    assert same()
    trainer.train_step(batch)
    trainer.train_step(batch)
    assert not same()
    trainer.train_step(batch)
    assert same()
    state = trainer.state()
    assert "target_net" in state
    again = make_trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.value_bootstrap=target",
                                                 "learner.target_update_interval=3"]))
    again.load_state(state)
    assert all(torch.equal(a, b) for a, b in zip(again.target_net.state_dict().values(),
                                                 trainer.target_net.state_dict().values()))


CONSISTENT = ["algorithm.unroll_steps=2", "algorithm.td_steps=2", "algorithm.hidden_size=16",
              "algorithm.latent_size=8", "algorithm.projection_size=8", "algorithm.value_support_size=5",
              "algorithm.reward_support_size=2", "algorithm.consistency_loss_weight=2"]


def test_reward_priorities_add_the_largest_reward_error_of_the_unroll():
    # one reward (1, after step 6) in a segment of 10; a network that predicts value 0 and reward 0 everywhere
    replay = Replay(SPEC, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(segment(SPEC, 10, rewards=np.eye(10)[6]))
    batch = replay.sample(32, 0, "test")
    priorities = {}
    for weight in (0.0, 2.0):
        trainer = make_trainer(SPEC, load_config(CARTPOLE, [*FAKE, f"learner.priority_reward_weight={weight}"]))
        with torch.no_grad():
            for head, zero_bin in ((trainer.net.value, 5), (trainer.net.reward, 2)):  # the middle bin is 0
                head.weight.zero_()
                head.bias.copy_(torch.where(torch.arange(head.bias.numel()) == zero_bin, 100.0, 0.0))
        priorities[weight] = trainer.train_step(batch)[1]
    assert np.allclose(priorities[0.0], np.abs(batch.target_values[:, 0]), atol=1e-4)  # the value error alone
    # the unroll of position p pays rewards[p] and rewards[p + 1]: positions 5 and 6 see the reward of 1
    sees_reward = np.isin(batch.positions, [5, 6])
    assert sees_reward.any() and not sees_reward.all()
    assert np.allclose(priorities[2.0] - priorities[0.0], np.where(sees_reward, 2.0, 0.0), atol=1e-4)


def test_the_consistency_loss_is_minus_the_cosine_of_the_projections_inside_the_episode():
    trainer = make_trainer(SPEC, load_config(CARTPOLE, CONSISTENT))
    assert trainer.extras == (UNROLL_OBS,)  # the learner asks batches for the unroll's observations
    term = trainer.terms[-1]
    assert isinstance(term, ConsistencyLoss) and term.weight == 2
    # a short episode: positions near its end unroll past it, and those steps weigh 0
    replay = Replay(SPEC, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(segment(SPEC, 3))
    batch = replay.targets(np.array([0, 1, 2]), 0, "test", extras=(UNROLL_OBS,))
    data = BatchTensors.of(batch)
    net = trainer.net
    steps = unroll(net, data.obs, data.actions)
    loss = term(steps, data)
    with torch.no_grad():
        expected = np.zeros(3)
        for i in range(3):
            for k in (1, 2):
                if batch.policy_weights[i, k]:
                    predicted = net.project(steps[k].latent[i:i + 1], with_prediction=True)[0]
                    target = net.project(net.initial(data.unroll_obs[i:i + 1, k - 1]).latent, with_prediction=False)[0]
                    expected[i] -= float(predicted @ target / (predicted.norm() * target.norm())) / 2
    assert batch.policy_weights.tolist() == [[1, 1, 1], [1, 1, 0], [1, 0, 0]]
    assert np.allclose(loss.detach().numpy(), expected, atol=1e-5)


def test_no_gradient_reaches_the_representation_through_the_consistency_targets():
    """SimSiam's stop-gradient: the representation of the observations reached is a target, not trained by
    the consistency loss. With the unroll's latents cut from the graph, the predicted branch no longer
    reaches the representation, so whatever gradient it gets could only come through the target branch:
    there must be none (and with the unroll attached, there is some: the loss does train it that way)."""
    trainer = make_trainer(SPEC, load_config(CARTPOLE, CONSISTENT))
    net, term = trainer.net, trainer.terms[-1]
    replay = Replay(SPEC, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(segment(SPEC, 10))
    data = BatchTensors.of(replay.targets(np.arange(8), 0, "test", extras=(UNROLL_OBS,)))
    representation = list(net.representation.parameters())

    def representation_gradient(cut_unroll: bool) -> float:
        net.zero_grad(set_to_none=True)
        steps = unroll(net, data.obs, data.actions)
        if cut_unroll:
            steps = [dataclasses.replace(out, latent=out.latent.detach()) for out in steps]
        term(steps, data).sum().backward()
        assert net.projection.prediction[0].weight.grad.abs().sum() > 0  # the loss trains the heads either way
        return sum(float(p.grad.abs().sum()) for p in representation if p.grad is not None)

    assert representation_gradient(cut_unroll=False) > 0
    assert representation_gradient(cut_unroll=True) == 0.0


def test_training_on_consistency_makes_the_dynamics_predict_the_next_representation():
    trainer = make_trainer(SPEC, load_config(CARTPOLE, [*CONSISTENT, "algorithm.policy_loss_weight=0",
                                                   "algorithm.value_loss_weight=0", "algorithm.reward_loss_weight=0"]))
    assert [type(t) for t in trainer.terms] == [ConsistencyLoss]
    replay = Replay(SPEC, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(segment(SPEC, 10))
    batch = replay.targets(np.arange(8), 0, "test", extras=(UNROLL_OBS,))  # every step inside the episode
    first = trainer.train_step(batch)[0]["consistency_loss"]
    for _ in range(200):
        last = trainer.train_step(batch)[0]["consistency_loss"]
    assert first > -0.9 and last < -0.95  # cosine similarity towards 1


def test_the_consistency_loss_needs_projection_heads():
    with pytest.raises(ConfigError, match="consistency_loss_weight.*no projection heads"):
        make_trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.consistency_loss_weight=2"]))
    assert make_trainer(SPEC, load_config(CARTPOLE, CONSISTENT[:-1])).net.projection is None  # off: no parameters


def test_random_shift_moves_each_image_by_at_most_four_pixels_with_its_channels_together():
    g = torch.Generator().manual_seed(0)
    images = torch.zeros(64, 2, 20, 20)
    images[:, :, 10, 10] = 1.0  # one lit pixel, away from the edges
    shifted = augment(images, ["shift"], g)
    assert shifted.shape == images.shape
    lit = shifted.nonzero()
    assert len(lit) == 64 * 2  # every image keeps its pixel, on both channels
    per_image = lit.view(64, 2, 4)
    assert torch.equal(per_image[:, 0, 2:], per_image[:, 1, 2:])  # the channels moved together
    offsets = per_image[:, 0, 2:] - 10
    assert offsets.abs().max() <= 4 and len({tuple(o.tolist()) for o in offsets}) > 10  # at random, per image


def test_random_intensity_scales_each_image_within_ten_percent_and_uint8_becomes_floats_in_0_1():
    g = torch.Generator().manual_seed(0)
    images = torch.full((256, 1, 4, 4), 200, dtype=torch.uint8)
    out = augment(images, ["intensity"], g)
    assert out.dtype == torch.float32
    scale = out[:, 0, 0, 0] / (200 / 255)
    assert torch.allclose(out, out[:, :1, :1, :1].expand_as(out))  # one factor per image
    assert scale.min() >= 0.9 - 1e-6 and scale.max() <= 1.1 + 1e-6 and scale.std() > 0.03


def test_augmentation_is_for_images_only():
    config = load_config(CARTPOLE, ["algorithm.augmentation=[shift]"])
    with pytest.raises(ConfigError, match="augments images"):
        make_trainer(DataSpec.discrete((4,), 2), config)


def test_a_support_of_zero_is_a_scalar_head_regressed_by_squared_error():
    from zenzero.learning.losses import scalar_loss
    from zenzero.models.support import support_to_scalar

    logits = torch.tensor([[0.5], [-0.25]])
    assert torch.equal(support_to_scalar(logits, 0), torch.tensor([0.5, -0.25]))
    assert torch.allclose(scalar_loss(logits, torch.tensor([1.0, -1.0]), 0), torch.tensor([0.25, 0.5625]))
    # a categorical support: the cross-entropy with the two-hot target (h(1) = sqrt(2) - 1 + 0.001 on [-1, 1])
    h = 2 ** 0.5 - 1 + 0.001
    three = torch.tensor([[0.0, 0.0, 0.0]])
    assert torch.allclose(scalar_loss(three, torch.tensor([1.0]), 1), torch.tensor([float(np.log(3.0))]), atol=1e-6)
    peaked = torch.tensor([[0.0, 1.0, 2.0]])
    log_p = torch.log_softmax(peaked, -1)[0]
    assert torch.allclose(scalar_loss(peaked, torch.tensor([1.0]), 1), -((1 - h) * log_p[1] + h * log_p[2]), atol=1e-6)


@pytest.mark.parametrize("kind", ["continuous", "factored"])
def test_the_sampled_policy_loss_reads_the_heads_log_probabilities_at_the_sampled_actions(kind):
    """-sum_k target_k log pi(a_k) over the K sampled actions; trained on targets that put everything on one
    sampled action, the policy comes to put its mass there."""
    from zenzero.models.actions import action_head
    from zenzero.specs import ActionSpec, EnvSpec

    action = (ActionSpec("continuous", (2,), 0, (-1.0, -2.0), (1.0, 2.0)) if kind == "continuous"
              else ActionSpec("factored", (2,), 5))
    spec = DataSpec(EnvSpec((3,), action), policy_size=4, num_sampled=4)
    config = load_config(CARTPOLE, ["algorithm.search=sampled", "algorithm.num_sampled_actions=4",
                                    "algorithm.unroll_steps=2", "algorithm.value_loss_weight=0",
                                    "algorithm.reward_loss_weight=0", "algorithm.value_support_size=5",
                                    "algorithm.reward_support_size=2"])
    trainer = make_trainer(spec, config)
    assert [type(t) for t in trainer.terms] == [PolicyLoss]
    policies = np.zeros((10, 4), np.float32)
    policies[:, 0] = 1.0  # the search put every visit on the first sampled action
    replay = Replay(spec, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(0))
    replay.insert(segment(spec, 10, policies=policies))
    batch = replay.targets(np.arange(8), 0, "test")
    tensors = BatchTensors.of(batch)
    head = action_head(action)
    with torch.no_grad():
        steps = unroll(trainer.net, tensors.obs, tensors.actions)
        by_hand = np.mean([sum(-(tensors.target_policies[i, k] * head.log_prob(
            steps[k].policy_logits[i:i + 1], tensors.sampled_actions[i:i + 1, k])[0]).sum().item()
            * tensors.policy_weights[i, k].item() * (1.0 if k == 0 else 0.5) for k in range(3)) for i in range(8)])
    first = trainer.train_step(batch)[0]["policy_loss"]
    assert first == pytest.approx(by_hand, rel=1e-4)
    for _ in range(40):
        last = trainer.train_step(batch)[0]["policy_loss"]
    assert last < first - 1.0, (first, last)
