"""The action heads (zenzero.models.actions) against torch.distributions, the samplers of the search against
the heads, the sampled-policy correction by hand, and discretised Box actions."""

import math

import numpy as np
import pytest
import torch
from torch import distributions as D

from zenzero.config import EnvConfig
from zenzero.envs.base import EnvError
from zenzero.envs.factory import make_env
from zenzero.models.actions import LOG_STD_MAX, LOG_STD_MIN, Categorical, Factored, Gaussian, action_head
from zenzero.search import DiscreteSampler, FactoredSampler, GaussianSampler
from zenzero.specs import ActionSpec


def squashed_gaussian(params: torch.Tensor, low, high) -> D.Distribution:
    dims = len(low)
    low, high = torch.tensor(low), torch.tensor(high)
    base = D.Independent(D.Normal(params[:, :dims], params[:, dims:].exp()), 1)
    return D.TransformedDistribution(base, [D.TanhTransform(), D.AffineTransform((high + low) / 2, (high - low) / 2)])


def test_the_categorical_head_is_torchs_categorical():
    torch.manual_seed(0)
    head, params = Categorical(5), torch.randn(4, 5)
    actions = torch.randint(0, 5, (4, 3))
    reference = D.Categorical(logits=params)
    assert torch.allclose(head.log_prob(params, actions), reference.log_prob(actions.T).T, atol=1e-6)
    assert torch.allclose(head.entropy(params), reference.entropy(), atol=1e-6)
    assert head.features(torch.tensor([2])).tolist() == [[0, 0, 1, 0, 0]]


def test_the_factored_head_is_independent_categoricals_per_dimension():
    torch.manual_seed(1)
    dims, bins = 3, 7
    head, params = Factored(dims, bins), torch.randn(4, dims * bins)
    actions = torch.randint(0, bins, (4, 5, dims))
    reference = D.Independent(D.Categorical(logits=params.reshape(4, dims, bins)), 1)
    assert torch.allclose(head.log_prob(params, actions), reference.log_prob(actions.transpose(0, 1)).T, atol=1e-5)
    assert torch.allclose(head.entropy(params), reference.entropy(), atol=1e-5)
    features = head.features(torch.tensor([[0, 6, 3]]))
    assert features.shape == (1, 21) and features[0].nonzero().flatten().tolist() == [0, 13, 17]


def test_the_gaussian_head_is_a_tanh_squashed_normal_within_the_bounds():
    torch.manual_seed(2)
    low, high = (-2.0, 0.0), (2.0, 1.0)
    head = Gaussian(low, high)
    params = head.params(torch.randn(6, 4) * 2)
    mean, log_std = params[:, :2], params[:, 2:]
    assert (log_std >= LOG_STD_MIN).all() and (log_std <= LOG_STD_MAX).all()
    assert head.params(torch.zeros(1, 4))[0].tolist() == pytest.approx([0, 0, 0, 0], abs=1e-6)  # new: std 1
    reference = squashed_gaussian(params, low, high)
    actions = reference.sample((3,)).transpose(0, 1)  # [B, K, D]
    assert (actions[..., 0].abs() <= 2).all() and (actions[..., 1] >= 0).all() and (actions[..., 1] <= 1).all()
    expected = reference.log_prob(actions.transpose(0, 1)).T
    assert torch.allclose(head.log_prob(params, actions), expected, atol=1e-3)
    # the entropy is the unsquashed Gaussian's
    assert torch.allclose(head.entropy(params), D.Independent(D.Normal(mean, log_std.exp()), 1).entropy(), atol=1e-5)
    # the dynamics see the action scaled to [-1, 1]
    assert head.features(torch.tensor([[2.0, 0.0], [-1.0, 0.75]])).tolist() == [[1.0, -1.0], [-0.5, 0.5]]
    # actions on the bounds have a finite log-probability (read just inside)
    assert torch.isfinite(head.log_prob(params[:1], torch.tensor([[[2.0, 0.0]]]))).all()


def test_heads_by_action_kind():
    assert isinstance(action_head(ActionSpec("discrete", (), 4)), Categorical)
    assert action_head(ActionSpec("factored", (2,), 11)).size == 22
    gaussian = action_head(ActionSpec("continuous", (3,), 0, (-1.0,) * 3, (1.0,) * 3))
    assert isinstance(gaussian, Gaussian) and gaussian.size == 6 and gaussian.feature_size == 3


def test_the_gaussian_sampler_draws_what_the_head_describes():
    """The search's numpy sampler and the trainer's torch head read the same parameters the same way."""
    rng = np.random.default_rng(0)
    low, high = (-2.0,), (2.0,)
    params = np.array([[0.5, math.log(0.3)]], np.float32)
    actions, logits, legal = GaussianSampler(k=20_000, low=low, high=high).sample(params, rng)
    assert actions.shape == (1, 20_000, 1) and legal.all() and (np.abs(actions) <= 2).all()
    reference = squashed_gaussian(torch.from_numpy(params), low, high).sample((20_000,)).numpy()
    assert abs(np.mean(actions) - reference.mean()) < 0.02 and abs(np.std(actions) - reference.std()) < 0.02
    assert np.allclose(logits, math.log(1 / 20_000))  # beta = pi at temperature 1: the correction is 1


def test_the_sampled_policy_correction_by_hand():
    """Priors of the sampled trees are beta_hat * pi / beta (Sampled MuZero, section 3.2), as logits."""
    rng = np.random.default_rng(0)
    pi = np.array([0.5, 0.3, 0.2])
    # temperature 2: beta proportional to pi^(1/2)
    beta = np.sqrt(pi) / np.sqrt(pi).sum()
    actions, logits, legal = DiscreteSampler(k=4, temperature=2.0).sample(np.log(pi)[None], rng)
    drawn = actions[0, legal[0]]
    counts = {a: int(c) for a, c in zip(*np.unique(drawn, return_counts=True))}  # merged slots: one per action
    assert len(drawn) == len(counts)
    # the sampler merged equal draws; recover each slot's count from its logit and check the formula
    for slot, action in enumerate(drawn):
        beta_hat = np.exp(logits[0, slot]) * beta[action] / pi[action]
        assert beta_hat * 4 == pytest.approx(round(beta_hat * 4), abs=1e-4) and round(beta_hat * 4) >= 1
    assert sum(round(np.exp(logits[0, s]) * beta[a] / pi[a] * 4) for s, a in enumerate(drawn)) == 4
    # a case fully by hand: Gaussian, one dimension, temperature 4 (beta's std twice pi's)
    sampler = GaussianSampler(k=2, low=(-10.0,), high=(10.0,), temperature=4.0)
    actions, logits, _ = sampler.sample(np.array([[0.0, 0.0]]), np.random.default_rng(1))
    u = np.arctanh(actions[0, :, 0] / 10.0)
    log_pi, log_beta = -0.5 * u**2, -0.5 * (u / 2) ** 2 - math.log(2)
    assert np.allclose(logits[0], np.log(0.5) + log_pi - log_beta, atol=1e-4)


def test_factored_sampler_slots_are_distinct_tuples_with_counts_in_their_priors():
    rng = np.random.default_rng(3)
    actions, logits, legal = FactoredSampler(k=50, dims=2, bins=2).sample(np.zeros((1, 4)), rng)
    used = actions[0, legal[0]]
    assert len({tuple(a) for a in used}) == len(used) <= 4
    assert np.exp(logits[0, legal[0]]).sum() == pytest.approx(1.0)  # beta = pi: the shares of the 50 draws


def test_a_box_discretised_into_bins_steps_the_env_with_the_bins_values():
    env = make_env(EnvConfig(id="Pendulum-v1", action_bins=11))
    assert env.spec.action == ActionSpec("factored", (1,), 11)
    assert env._native(np.array([0])).tolist() == [-2.0] and env._native(np.array([10])).tolist() == [2.0]
    assert env._native(np.array([5])).tolist() == [0.0]
    env.reset(seed=0)
    assert np.isfinite(env.step(np.array([3])).reward)
    with pytest.raises(EnvError, match="not a Box"):
        make_env(EnvConfig(id="CartPole-v1", action_bins=5))
    with pytest.raises(EnvError, match="at least 2"):
        make_env(EnvConfig(id="Pendulum-v1", action_bins=1))
