"""Inputs and outputs shared by every implementation of the search."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zenzero.config import AlgorithmConfig


@dataclass(frozen=True)
class SearchParams:
    """Knobs of one search; defaults are the papers' (MuZero; Gumbel MuZero for the gumbel_* ones)."""

    num_simulations: int = 50
    discount: float = 0.997
    pb_c_init: float = 1.25    # c1
    pb_c_base: float = 19652.0  # c2
    dirichlet_alpha: float = 0.3
    dirichlet_weight: float = 0.25
    # Gumbel MuZero: root sequential halving and improved-policy selection inside the tree
    gumbel: bool = False
    max_considered: int = 16
    maxvisit_init: float = 50.0
    value_scale: float = 0.1
    gumbel_scale: float = 1.0
    # EfficientZero: the model predicts value prefixes, reset every `value_prefix_horizon` steps (0: rewards)
    value_prefix_horizon: int = 0
    # pUCT: the smallest Q range the tree's min-max normalisation divides by (0: the MuZero paper's, none)
    q_range_floor: float = 0.0

    @classmethod
    def from_config(cls, algo: AlgorithmConfig, num_simulations: int | None = None) -> "SearchParams":
        """Returns the config's knobs (`gumbel` stays off: the Gumbel policies turn it on)."""
        return cls(num_simulations=num_simulations or algo.num_simulations, discount=algo.discount,
                   pb_c_init=algo.pb_c_init, pb_c_base=algo.pb_c_base,
                   dirichlet_alpha=algo.dirichlet_alpha, dirichlet_weight=algo.dirichlet_weight,
                   max_considered=algo.max_considered_actions, gumbel_scale=algo.gumbel_scale,
                   value_prefix_horizon=algo.value_prefix_horizon, q_range_floor=algo.q_range_floor)


@dataclass(frozen=True)
class SearchResult:
    visit_counts: np.ndarray  # [B, W] int64: visits of each root child
    root_values: np.ndarray   # [B] float64: mean backed-up value at each root
    q_values: np.ndarray      # [B, W] float64: Q of each visited root child (0 where unvisited)
    policy: np.ndarray        # [B, W] float64: training target (Gumbel: improved policy; else visit shares)
    action: np.ndarray        # [B] int64: Gumbel's chosen action, else the most visited


def dirichlet_noise(rng: np.random.Generator, legal_masks: np.ndarray, alpha: float) -> np.ndarray:
    """Returns Dirichlet(alpha) samples over each row's legal actions [B, A] (0 on illegal ones)."""
    gamma = rng.gamma(alpha, 1.0, size=legal_masks.shape) * legal_masks
    total = gamma.sum(axis=1, keepdims=True)
    uniform = legal_masks / np.maximum(legal_masks.sum(axis=1, keepdims=True), 1)
    return np.where(total > 0, gamma / np.where(total > 0, total, 1.0), uniform)


def visit_policy(visit_counts: np.ndarray, temperature: float = 1.0) -> np.ndarray:
    """Returns visit_counts^(1/T) normalised per row [B, A] (the search policy at temperature T)."""
    counts = visit_counts.astype(np.float64)
    scaled = counts ** (1.0 / temperature) if temperature != 1.0 else counts
    total = scaled.sum(axis=1, keepdims=True)
    return scaled / np.where(total > 0, total, 1.0)


def sample_actions(rng: np.random.Generator, visit_counts: np.ndarray, temperature: float) -> np.ndarray:
    """Returns one action per row [B], drawn from the visit policy at the temperature."""
    policy = visit_policy(visit_counts, temperature)
    cumulative = policy.cumsum(axis=1)
    draws = rng.random((policy.shape[0], 1)) * cumulative[:, -1:]
    return np.minimum((cumulative <= draws).sum(axis=1), policy.shape[1] - 1).astype(np.int64)
