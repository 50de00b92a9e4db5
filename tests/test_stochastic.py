"""Stochastic MuZero's learner side: the chance encoder's straight-through gradient, the unroll through
afterstates and chance codes, its loss terms by hand, and training on 2048's own chance outcomes."""

import numpy as np
import pytest
import torch
from conftest import CARTPOLE

from zenzero.algorithms import data_spec, make_trainer
from zenzero.bus.messages import UNROLL_OBS
from zenzero.config import ConfigError, load_config
from zenzero.envs.factory import env_spec, make_env
from zenzero.learning.losses import (
    AfterstateValueLoss,
    BatchTensors,
    ChanceLoss,
    CommitmentLoss,
    PolicyLoss,
    RewardLoss,
    ValueLoss,
    stochastic_unroll,
    straight_through,
)
from zenzero.models.support import scalar_to_support, support_to_scalar
from zenzero.replay.replay import Replay
from zenzero.testing.fakes import segment

STOCHASTIC = ["env.id='2048'", "algorithm.search=stochastic", "algorithm.num_chance_outcomes=32",
              "algorithm.unroll_steps=3", "algorithm.td_steps=3", "algorithm.value_support_size=10",
              "algorithm.reward_support_size=10", "algorithm.hidden_size=32", "algorithm.latent_size=16"]


def test_the_straight_through_code_is_one_hot_forward_and_the_softmax_backward():
    torch.manual_seed(0)
    logits = torch.randn(5, 7, requires_grad=True)
    code, soft = straight_through(logits)
    assert torch.equal(code.detach(), torch.nn.functional.one_hot(logits.argmax(-1), 7).float())
    assert torch.allclose(soft, torch.softmax(logits, -1))
    weights = torch.randn(5, 7)
    (code * weights).sum().backward()
    through_code = logits.grad.clone()
    logits.grad = None
    (torch.softmax(logits, -1) * weights).sum().backward()
    assert torch.allclose(through_code, logits.grad) and through_code.abs().sum() > 0


def play_2048(steps: int, seed: int = 0):
    """Returns a real 2048 segment of random play (observations, actions, rewards, chance outcomes)."""
    env = make_env(load_config(CARTPOLE, ["env.id='2048'"]).env)
    rng = np.random.default_rng(seed)
    step = env.reset(seed=seed)
    obs, actions, rewards, chances = [step.obs], [], [], []
    for _ in range(steps):
        action = int(rng.choice(np.flatnonzero(step.legal)))
        step = env.step(action)
        obs.append(step.obs), actions.append(action), rewards.append(step.reward), chances.append(step.chance)
        if step.terminated:
            break
    return np.stack(obs), np.array(actions), np.array(rewards, np.float32), np.array(chances)


def batch_of(config, seed=0, size=16):
    spec = data_spec(env_spec(config.env), config)
    obs, actions, rewards, chances = play_2048(60, seed)
    n = len(actions)
    replay = Replay(spec, capacity=200, discount=0.999, unroll_steps=3, td_steps=3, rng=np.random.default_rng(seed))
    replay.insert(segment(spec, n, obs=obs, actions=actions, rewards=rewards, chance_outcomes=chances,
                          terminated=False))
    return spec, replay.targets(np.arange(size), 0, "test", extras=(UNROLL_OBS,))


def test_the_stochastic_terms_by_hand():
    config = load_config(CARTPOLE, STOCHASTIC)
    spec, batch = batch_of(config)
    trainer = make_trainer(spec, config)
    assert [type(t) for t in trainer.terms] == [PolicyLoss, ValueLoss, RewardLoss, ChanceLoss, AfterstateValueLoss,
                                                CommitmentLoss]
    assert UNROLL_OBS in trainer.extras
    data = BatchTensors.of(batch)
    with torch.no_grad():
        steps = stochastic_unroll(trainer.net, data.obs, data.actions, data.unroll_obs)
    assert len(steps) == 4 and steps[0].chance is None
    chance_by_hand = commitment_by_hand = q_by_hand = 0.0
    for k in range(3):  # each recurrent step's loss weighs 1/K
        step = steps[k + 1].chance
        assert step.code.shape == (16, 32) and torch.equal(step.code.sum(-1), torch.ones(16))
        # the code is the one-hot argmax of the encoder's logits of the observations before and after the step
        before = data.obs if k == 0 else data.unroll_obs[:, k - 1]
        assert torch.equal(step.code.argmax(-1), trainer.net.encode(before, data.unroll_obs[:, k]).argmax(-1))
        weight = data.reward_weights[:, k] / 3
        chance_by_hand += -(step.code * torch.log_softmax(step.chance_logits, -1)).sum(-1) * weight
        commitment_by_hand += ((step.code - step.soft_code) ** 2).sum(-1) * weight
        # Q of the action taken at step k against the value target of the position it was taken in
        two_hot = scalar_to_support(data.target_values[:, k], 10)
        q_by_hand += -(two_hot * torch.log_softmax(step.q_logits, -1)).sum(-1) * data.value_weights[:, k] / 3
    terms = {type(t).__name__: t for t in trainer.terms}
    assert torch.allclose(terms["ChanceLoss"](steps, data), chance_by_hand, atol=1e-5)
    assert torch.allclose(terms["CommitmentLoss"](steps, data), commitment_by_hand, atol=1e-6)
    assert torch.allclose(terms["AfterstateValueLoss"](steps, data), q_by_hand, atol=1e-5)


def test_the_encoder_learns_through_the_dynamics_and_the_chance_head_learns_the_envs_odds():
    config = load_config(CARTPOLE, STOCHASTIC)
    spec, batch = batch_of(config)
    trainer = make_trainer(spec, config)
    trainer.train_step(batch)
    encoder_grads = [p.grad for p in trainer.net.encoder.parameters()]
    assert all(g is not None for g in encoder_grads) and sum(g.abs().sum() for g in encoder_grads) > 0
    # with the env's own outcomes as codes the chance head learns their distribution: a tile 2 (p 0.9) or 4
    # on an empty cell, so its cross-entropy falls towards that entropy
    truth = load_config(CARTPOLE, [*STOCHASTIC, "algorithm.true_chance_codes=true"])
    trainer = make_trainer(spec, truth)
    assert "CommitmentLoss" not in [type(t).__name__ for t in trainer.terms]
    first = trainer.train_step(batch)[0]["chance_loss"]
    for _ in range(60):
        last = trainer.train_step(batch)[0]["chance_loss"]
    assert first > np.log(32) - 0.5 and last < first - 1.0, (first, last)
    data = BatchTensors.of(batch)
    with torch.no_grad():
        steps = stochastic_unroll(trainer.net, data.obs, data.actions, None, data.chance_outcomes)
        assert torch.equal(steps[1].chance.code.argmax(-1), data.chance_outcomes[:, 0])
        assert support_to_scalar(steps[1].chance.q_logits, 10).shape == (16,)


def test_true_chance_codes_need_the_envs_number_of_outcomes():
    from zenzero.cli import check_run_config

    with pytest.raises(ConfigError, match="true_chance_codes.*'2048' has 32.*it is 8"):
        check_run_config(load_config(CARTPOLE, [*STOCHASTIC, "algorithm.true_chance_codes=true",
                                                "algorithm.num_chance_outcomes=8"]))
    check_run_config(load_config(CARTPOLE, [*STOCHASTIC, "algorithm.true_chance_codes=true"]))


def test_the_chance_encoder_reads_the_observation_before_the_transition_as_well_as_after():
    # which tile chance placed shows only against the board before it (the paper's e(o<=t+1))
    config = load_config(CARTPOLE, STOCHASTIC)
    spec, batch = batch_of(config)
    net = make_trainer(spec, config).net
    data = BatchTensors.of(batch)
    after = data.unroll_obs[:, 0]
    with torch.no_grad():
        assert not torch.allclose(net.encode(data.obs, after), net.encode(data.unroll_obs[:, 1], after))
        assert torch.equal(net.encode(data.obs, after), net.encode(data.obs.clone(), after.clone()))
