"""The trainer: the loss is the sum of the enabled terms, and target-network bootstraps are what they say."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import CARTPOLE

from zenzero.bus.messages import BOOTSTRAPS, DataSpec
from zenzero.config import load_config
from zenzero.learning.losses import EntropyBonus, PolicyLoss, RewardLoss, ValueLoss
from zenzero.learning.trainer import Trainer
from zenzero.models.support import value_transform
from zenzero.replay.replay import Replay
from zenzero.testing.fakes import segment

SPEC = DataSpec.discrete((2,), 3)
FAKE = ["algorithm.network=zenzero.testing.fakes:FakeNetwork", "algorithm.value_support_size=5",
        "algorithm.reward_support_size=2", "algorithm.unroll_steps=2", "algorithm.td_steps=2"]


def _batch(extras=(), seed=0):
    replay = Replay(SPEC, capacity=100, discount=0.9, unroll_steps=2, td_steps=2, rng=np.random.default_rng(seed))
    replay.insert(segment(SPEC, 10, rng=np.random.default_rng(seed)))
    return replay.sample(6, 0, "test", extras=extras)


def test_the_loss_is_the_weighted_sum_of_the_enabled_terms():
    trainer = Trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.entropy_loss_weight=0.5"]))
    assert [type(t) for t in trainer.terms] == [PolicyLoss, ValueLoss, RewardLoss, EntropyBonus]
    assert trainer.extras == ()
    losses, priorities = trainer.train_step(_batch())
    algo = load_config(CARTPOLE, FAKE).algorithm
    expected = (algo.policy_loss_weight * losses["policy_loss"] + algo.value_loss_weight * losses["value_loss"]
                + algo.reward_loss_weight * losses["reward_loss"] + 0.5 * losses["policy_entropy_loss"])
    assert losses["loss"] == pytest.approx(expected, rel=1e-5)  # importance weights are 1 without priorities
    assert priorities.shape == (6,) and (priorities >= 0).all()
    assert losses["policy_entropy_loss"] < 0  # minus the entropy
    plain = Trainer(SPEC, load_config(CARTPOLE, FAKE))
    assert "policy_entropy_loss" not in plain.train_step(_batch())[0]  # weight 0: not a term at all


def test_target_network_bootstraps_against_hand_computed_values():
    trainer = Trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.value_bootstrap=target"]))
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
    trainer = Trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.value_bootstrap=target",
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
    again = Trainer(SPEC, load_config(CARTPOLE, [*FAKE, "algorithm.value_bootstrap=target",
                                                 "learner.target_update_interval=3"]))
    again.load_state(state)
    assert all(torch.equal(a, b) for a, b in zip(again.target_net.state_dict().values(),
                                                 trainer.target_net.state_dict().values()))
