"""Action samplers of Sampled MuZero: K actions per node drawn from beta = pi^(1/temperature).

Each sampler returns the sampled actions [N, K, ...], the prior logits the trees should use,
log(beta_hat * pi / beta) (beta_hat: the empirical distribution of the draws; the paper's correction),
and which of the K slots hold an action (draws of the same discrete action are merged into one slot).
"""

from __future__ import annotations

import numpy as np


def _log_softmax(logits: np.ndarray) -> np.ndarray:
    shifted = logits - logits.max(axis=-1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(axis=-1, keepdims=True))


def _draw(rng: np.random.Generator, log_beta: np.ndarray, k: int) -> np.ndarray:
    """Returns k draws per row [N, k] from the categorical distributions exp(log_beta) [N, A]."""
    cumulative = np.exp(log_beta).cumsum(axis=-1)
    u = rng.random((*log_beta.shape[:-1], k, 1)) * cumulative[..., None, -1:]
    return np.minimum((cumulative[..., None, :] <= u).sum(-1), log_beta.shape[-1] - 1)


def _merge(draws: np.ndarray, log_correction: np.ndarray, k: int):
    """Merges equal rows of `draws` [N, K, ...]; returns slots, logits log(count / K) + correction, legal."""
    n = draws.shape[0]
    actions = np.zeros_like(draws)
    logits = np.full((n, k), -np.inf, np.float32)
    legal = np.zeros((n, k), bool)
    for i in range(n):
        flat = draws[i].reshape(k, -1)
        unique, first, counts = np.unique(flat, axis=0, return_index=True, return_counts=True)
        m = len(unique)
        actions[i, :m] = draws[i][first]
        logits[i, :m] = np.log(counts / k) + log_correction[i, first]
        legal[i, :m] = True
    return actions, logits, legal


class DiscreteSampler:
    """K draws with replacement from a categorical policy over A actions (policy: logits [N, A])."""

    def __init__(self, k: int, temperature: float = 1.0):
        self.k, self.temperature = k, temperature

    def sample(self, policy: np.ndarray, rng: np.random.Generator):
        log_pi = _log_softmax(np.asarray(policy, np.float64))
        log_beta = _log_softmax(log_pi / self.temperature)
        draws = _draw(rng, log_beta, self.k)                                     # [N, K]
        rows = np.arange(len(draws))[:, None]
        return _merge(draws, log_pi[rows, draws] - log_beta[rows, draws], self.k)


class FactoredSampler:
    """K draws of D independent categorical dimensions (policy: logits [N, D * bins])."""

    def __init__(self, k: int, dims: int, bins: int, temperature: float = 1.0):
        self.k, self.dims, self.bins, self.temperature = k, dims, bins, temperature

    def sample(self, policy: np.ndarray, rng: np.random.Generator):
        log_pi = _log_softmax(np.asarray(policy, np.float64).reshape(-1, self.dims, self.bins))
        log_beta = _log_softmax(log_pi / self.temperature)
        draws = _draw(rng, log_beta, self.k).transpose(0, 2, 1)                   # [N, K, D]
        n = np.arange(len(draws))[:, None, None]
        d = np.arange(self.dims)[None, None, :]
        correction = (log_pi[n, d, draws] - log_beta[n, d, draws]).sum(-1)         # [N, K]
        return _merge(draws, correction, self.k)


class GaussianSampler:
    """K draws from a diagonal Gaussian squashed by tanh into [low, high] (policy: [N, 2 * D] = means then
    log standard deviations of u, the action being mid + half * tanh(u); `zenzero.models.actions.Gaussian`).
    beta widens the standard deviation by sqrt(temperature); pi / beta is computed on u, where the tanh's
    Jacobian, the same for both, cancels."""

    def __init__(self, k: int, low, high, temperature: float = 1.0):
        low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        self.k, self.dims, self.temperature = k, len(low), temperature
        self.mid, self.half = (high + low) / 2, (high - low) / 2

    def sample(self, policy: np.ndarray, rng: np.random.Generator):
        policy = np.asarray(policy, np.float64)
        mean, log_std = policy[:, None, : self.dims], policy[:, None, self.dims:]
        std = np.exp(log_std)
        beta_std = std * np.sqrt(self.temperature)
        u = mean + beta_std * rng.standard_normal((len(policy), self.k, self.dims))
        z_pi, z_beta = (u - mean) / std, (u - mean) / beta_std
        log_pi = (-0.5 * z_pi**2 - np.log(std)).sum(-1)
        log_beta = (-0.5 * z_beta**2 - np.log(beta_std)).sum(-1)
        logits = (np.log(1.0 / self.k) + log_pi - log_beta).astype(np.float32)
        actions = (self.mid + self.half * np.tanh(u)).astype(np.float32)
        return actions, logits, np.ones((len(policy), self.k), bool)
