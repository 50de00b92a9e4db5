"""MuZero's training targets as pure functions over arrays: numpy in, numpy out, no replay.

Every function sees the trajectory that follows a sampled position t, as the replay gathers it from its
ring: the rewards of the M = K + n actions from t on and the players to move at o_t .. o_{t+M} (K unroll
steps, n TD steps), and `length`, the steps from t to its segment's final observation. Entries at or past
`length` come from beyond the segment's end: the targets give them coefficient 0 (any finite value does),
and the player to move at o_{t+length} stands for every later one.

Value targets are n-step returns: for unroll step k, the rewards of actions t+k .. t+k+h-1 discounted and
seen from the player to move at t+k (the other player's rewards negated), then the value of o_{t+k+h}
with the signed discount gamma^h, h being the step's TD horizon (n, or shorter with EfficientZero's
off-policy correction). A window reaching the segment's end closes there: with the bootstrap of the final
observation when the episode was cut (truncated), with none when it terminated. Steps at or past the end
get no target (0). Reward targets are the rewards, or EfficientZero's value prefixes. Both are linear in
the rewards, so RND's intrinsic rewards can be added by a learner given their coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ValueParts:
    """The n-step value targets of a batch's unroll steps as parts; the target of step k is
    partial[:, k] + bootstrap_discount[:, k] * value(o_{t + bootstrap_step[:, k]}).

    partial             [B, K+1] float64: the discounted rewards inside each window, seen from the player to move
    bootstrap_discount  [B, K+1] float64: the signed discount of the bootstrap value (negative when the other
                        player moves at the bootstrap observation); 0 where there is none
    bootstrap_step      [B, K+1] int64: steps from t to the observation whose value closes the window
    """

    partial: np.ndarray
    bootstrap_discount: np.ndarray
    bootstrap_step: np.ndarray


@dataclass(frozen=True)
class IntrinsicParts:
    """What a learner needs to add rewards of its own r'_j (of action t+j, j < M) to the targets:
    target_rewards[:, k] += sum_j reward_coefficients[:, k, j] r'_j, and the same for the values.

    next_weights        [B, M] float32: 1 where action t+j was taken in the episode (before its end)
    reward_coefficients [B, K, M] float32: of r'_j in the reward target of step k (value prefixes included)
    value_coefficients  [B, K+1, M] float32: of r'_j in the value target of step k (its window's coefficient)
    """

    next_weights: np.ndarray
    reward_coefficients: np.ndarray
    value_coefficients: np.ndarray


def td_horizons(age: np.ndarray, *, td_steps: int, off_policy_age: int = 0) -> np.ndarray:
    """Returns the TD horizons [...] int64 of positions of ages `age` [...] (replay rows written since each):
    td_steps, or with the off-policy correction td_steps - age // off_policy_age, at least 1 (EfficientZero
    section 4.3: older data were collected by an older policy, so they bootstrap sooner)."""
    if not off_policy_age:
        return np.full(np.shape(age), td_steps, np.int64)
    return np.clip(td_steps - age // off_policy_age, 1, td_steps)


def reward_targets(rewards: np.ndarray, *, value_prefix_horizon: int = 0) -> np.ndarray:
    """Returns the reward targets [B, K] of the unroll's rewards [B, K]: the rewards themselves, or with a
    value prefix of horizon H the sums of rewards since the last reset, at every H-th step (EfficientZero)."""
    horizon = value_prefix_horizon
    if not horizon:
        return rewards
    k = rewards.shape[1]
    sums = rewards.cumsum(axis=1)
    first = (np.arange(k) // horizon) * horizon  # the step each prefix starts at
    before = np.where(first > 0, sums[:, np.maximum(first - 1, 0)], 0.0)
    return sums - before


def _window(length: np.ndarray, horizon: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Returns the steps from t of the n rewards each value target counts, held at `length` [B, K+1, n],
    and whether each counts [B, K+1, n]: before the segment's end and inside the step's TD horizon."""
    window = np.arange(horizon.shape[1])[:, None] + np.arange(n)   # [K+1, n]: step k + i
    steps = np.minimum(window, length[:, None, None])
    counted = (window < length[:, None, None]) & (np.arange(n) < horizon[..., None])
    return steps, counted


def value_coefficients(to_play: np.ndarray, length: np.ndarray, horizon: np.ndarray, *,
                       discount: float) -> np.ndarray:
    """Returns the coefficient [B, K+1, n] of the reward of action t+k+i in the value target of unroll step k:
    discount^i, negated when the other player moves at t+k+i, 0 at or past the segment's end or the TD horizon.

    to_play  [B, K+n+1] int: the player to move at o_t .. o_{t+K+n}
    length   [B] int: steps from t to its segment's final observation
    horizon  [B, K+1] int: the TD horizon of each unroll step (1 .. n; `td_horizons`)
    """
    return _coefficients(to_play, length, horizon, discount)[1]


def _coefficients(to_play: np.ndarray, length: np.ndarray, horizon: np.ndarray,
                  discount: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns `_window`'s steps [B, K+1, n], `value_coefficients` [B, K+1, n] and the player to move at
    each unroll step [B, K+1] (at the final observation past the end)."""
    n = to_play.shape[1] - horizon.shape[1]
    if n < 1 or to_play.shape[0] != horizon.shape[0]:
        raise ValueError(f"to_play {to_play.shape} must be [B, K+n+1] for TD horizons {horizon.shape} [B, K+1], "
                         "n >= 1: the players to move at o_t .. o_(t+K+n)")
    steps, counted = _window(length, horizon, n)
    player = np.take_along_axis(to_play, np.minimum(np.arange(horizon.shape[1]), length[:, None]), axis=1)
    # rewards of the other player's positions count with the opposite sign
    sign = np.where(to_play[np.arange(len(to_play))[:, None, None], steps] == player[..., None], 1.0, -1.0)
    return steps, counted * sign * discount ** np.arange(n), player


def value_parts(rewards: np.ndarray, to_play: np.ndarray, length: np.ndarray, horizon: np.ndarray,
                terminated: np.ndarray, *, discount: float) -> ValueParts:
    """Returns the n-step value targets of a batch's K+1 unroll steps as parts (see `ValueParts`).

    rewards     [B, K+n] float: the rewards of actions t .. t+K+n-1 (those at or past `length` count 0)
    to_play     [B, K+n+1] int: the player to move at o_t .. o_{t+K+n} (-1 everywhere in one-player games)
    length      [B] int: steps from t to its segment's final observation
    horizon     [B, K+1] int: the TD horizon of each unroll step (1 .. n; `td_horizons`)
    terminated  [B] bool: the episode terminated at the segment's final observation (else it was cut: the
                final observation's value bootstraps the windows that reach it)
    """
    if rewards.shape != (to_play.shape[0], to_play.shape[1] - 1):
        raise ValueError(f"rewards {rewards.shape} must be [B, K+n] for to_play {to_play.shape} [B, K+n+1]: "
                         "one reward per action between the observations")
    steps, coefficients, player = _coefficients(to_play, length, horizon, discount)
    batch = np.arange(len(rewards))
    partial = (rewards[batch[:, None, None], steps] * coefficients).sum(-1)
    unroll = np.arange(horizon.shape[1])                            # [K+1]: step k
    boot = np.minimum(unroll + horizon, length[:, None])
    inside = unroll < length[:, None]
    boot_sign = np.where(to_play[batch[:, None], boot] == player, 1.0, -1.0)
    bootstrap = np.where(inside, boot_sign * discount ** (boot - unroll).astype(np.float64), 0.0)
    bootstrap = np.where(inside & (boot == length[:, None]) & terminated[:, None], 0.0, bootstrap)
    return ValueParts(partial, bootstrap, boot)


def intrinsic_parts(to_play: np.ndarray, length: np.ndarray, horizon: np.ndarray, *, discount: float,
                    value_prefix_horizon: int = 0) -> IntrinsicParts:
    """Returns the coefficients of rewards a learner adds (RND's intrinsic rewards) in the targets of a
    batch's unroll steps (see `IntrinsicParts`): the same discounts, horizons, signs and value-prefix sums as
    `value_parts` and `reward_targets` give the stored rewards. Arguments as `value_coefficients`'s:

    to_play  [B, K+n+1] int: the player to move at o_t .. o_{t+K+n}
    length   [B] int: steps from t to its segment's final observation
    horizon  [B, K+1] int: the TD horizon of each unroll step (1 .. n)
    """
    batch, k_steps, m = len(to_play), horizon.shape[1] - 1, to_play.shape[1] - 1
    n = m - k_steps
    taken = np.arange(m) < length[:, None]                                  # [B, M]
    # value: the target at step k counts the reward of action k + i with the window's coefficient
    coefficients = value_coefficients(to_play, length, horizon, discount=discount)
    value = np.zeros((batch, k_steps + 1, m))
    rows, steps = np.arange(batch)[:, None, None], np.arange(k_steps + 1)[None, :, None]
    value[rows, steps, steps + np.arange(n)] = coefficients
    # reward: the target at step k is the reward of action k, or its value prefix (linear in the rewards)
    prefix = reward_targets(np.eye(k_steps), value_prefix_horizon=value_prefix_horizon).T   # [K, K]
    inside = np.arange(k_steps + 1) < length[:, None]                       # [B, K+1]
    reward = np.zeros((batch, k_steps, m))
    reward[:, :, :k_steps] = prefix[None] * inside[:, None, :k_steps]
    return IntrinsicParts(taken.astype(np.float32), reward.astype(np.float32), value.astype(np.float32))
