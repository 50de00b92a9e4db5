"""The value transform, the pure target maths (`zenzero.replay.targets`) and the replay's training targets
against hand-computed cases."""

import math

import numpy as np
import pytest
import torch

from zenzero.bus.messages import BOOTSTRAPS, NEXT_OBS, UNROLL_OBS, Segment
from zenzero.models.support import inverse_value_transform, scalar_to_support, support_to_scalar, value_transform
from zenzero.replay import targets
from zenzero.replay.replay import Replay
from zenzero.specs import DataSpec


def test_value_transform_hand_computed():
    x = torch.tensor([0.0, 3.0, -3.0, 8.0, 200.0])
    expected = [0.0, 1.0 + 0.003, -1.003, 2.0 + 0.008, math.sqrt(201) - 1 + 0.2]
    assert torch.allclose(value_transform(x), torch.tensor(expected), atol=1e-6)


def test_inverse_value_transform_inverts():
    x = torch.linspace(-1000, 1000, 2001, dtype=torch.float64)
    assert torch.allclose(inverse_value_transform(value_transform(x)), x, atol=1e-6)


def test_two_hot_support_hand_computed():
    # h(3) = 1.003: weight 0.997 on bin 1, 0.003 on bin 2 of the support [-2, 2]
    support = scalar_to_support(torch.tensor([3.0]), 2)
    assert torch.allclose(support, torch.tensor([[0, 0, 0, 0.997, 0.003]]), atol=1e-6)
    # clipped at the edge: h(100) > 2
    assert torch.allclose(scalar_to_support(torch.tensor([100.0]), 2), torch.tensor([[0, 0, 0, 0, 1.0]]))
    # negative: h(-3) = -1.003 -> 0.003 on bin -2, 0.997 on bin -1
    assert torch.allclose(scalar_to_support(torch.tensor([-3.0]), 2), torch.tensor([[0.003, 0.997, 0, 0, 0]]),
                          atol=1e-6)


def test_support_round_trip_through_logits():
    x = torch.tensor([0.0, 1.0, 5.5, -7.25, 150.0])
    probs = scalar_to_support(x, 25)
    assert torch.allclose(support_to_scalar(torch.log(probs + 1e-12), 25), x, atol=1e-3)


SPEC = DataSpec.discrete((1,), 2)
G = 0.9


def _segment(rewards, *, terminated, positions=None, seq=0, to_play=None, last_value=None):
    """Observation k is [k + 100 seq] and its stored search value 10 + k (the last: `last_value`)."""
    t = len(rewards)
    values = 10.0 + np.arange(t + 1, dtype=np.float32)
    values[t] = values[t] if last_value is None else last_value
    return Segment(
        sender="c", collector_id="c", seq=seq, model_version=0,
        obs=np.arange(t + 1, dtype=np.float32)[:, None] + 100 * seq,
        actions=np.arange(t, dtype=np.int64) % 2,
        rewards=np.asarray(rewards, np.float32),
        root_values=values,
        policies=np.tile(np.array([0.25, 0.75], np.float32), (t, 1)),
        legal_masks=np.ones((t, 2), bool), incarnation=0,
        to_play=np.full(t + 1, -1, np.int8) if to_play is None else np.asarray(to_play, np.int8),
        num_positions=positions or t, terminated=terminated)


def _replay(unroll=2, td=2):
    return Replay(SPEC, capacity=1000, discount=G, unroll_steps=unroll, td_steps=td, rng=np.random.default_rng(0))


def test_targets_inside_an_episode():
    replay = _replay()
    replay.insert(_segment([1, 2, 3, 4, 5, 6], terminated=True))
    b = replay.targets(np.array([0]), 0, "a")
    # position k: r_k + G r_{k+1}, then the search value of o_{k+2} (10 + k + 2) with G^2
    assert np.allclose(b.target_values[0], [1 + G * 2 + G**2 * 12, 2 + G * 3 + G**2 * 13, 3 + G * 4 + G**2 * 14])
    partial, discount, boot = replay.value_parts(np.array([0]))
    assert np.allclose(partial[0], [1 + G * 2, 2 + G * 3, 3 + G * 4])
    assert np.allclose(discount[0], [G**2] * 3) and np.array_equal(boot[0], [2, 3, 4])
    assert np.allclose(b.target_rewards[0], [1, 2]) and np.allclose(b.reward_weights[0], 1)
    assert np.array_equal(b.actions[0], [0, 1])
    assert np.allclose(b.policy_weights[0], 1) and np.allclose(b.target_policies[0, :, 1], 0.75)


def test_targets_at_a_terminal_end():
    replay = _replay()
    replay.insert(_segment([1, 2, 3], terminated=True))
    b = replay.targets(np.array([1]), 0, "a")
    # position 1: r1 + G r2, window closes at the terminal o_3: no bootstrap
    # position 2: r2 only, terminal; position 3: absorbing terminal state, value 0, policy masked
    assert np.allclose(b.target_values[0], [2 + G * 3, 3, 0])
    assert np.allclose(replay.value_parts(np.array([1]))[1][0], [0, 0, 0])
    assert np.allclose(b.value_weights[0], [1, 1, 1])
    assert np.allclose(b.policy_weights[0], [1, 1, 0])
    assert np.allclose(b.target_policies[0, 2], 0)
    assert np.allclose(b.target_rewards[0], [2, 3]) and np.allclose(b.reward_weights[0], [1, 1])
    b = replay.targets(np.array([2]), 0, "a")
    assert np.allclose(b.target_rewards[0], [3, 0]) and np.allclose(b.reward_weights[0], [1, 1])


def test_targets_at_a_truncated_end_bootstrap_from_the_last_observation():
    replay = _replay()
    replay.insert(_segment([1, 2, 3], terminated=False, last_value=50.0))
    b = replay.targets(np.array([1]), 0, "a")
    # position 2: r2 then the value of the last observation o_3 (50) with G^1; position 3: beyond the cut
    assert np.allclose(b.target_values[0], [2 + G * 3 + G**2 * 50, 3 + G * 50, 0])
    partial, discount, boot = replay.value_parts(np.array([1]))
    assert np.allclose(discount[0], [G**2, G, 0]) and np.array_equal(boot[0, :2], [3, 3])
    assert np.allclose(b.value_weights[0], [1, 1, 0]) and np.allclose(b.policy_weights[0], [1, 1, 0])
    b = replay.targets(np.array([2]), 0, "a")
    assert np.allclose(b.reward_weights[0], [1, 0])


def test_segment_tail_is_used_for_targets_but_not_sampled():
    replay = _replay()
    replay.insert(_segment([1, 2, 3, 4, 5], terminated=False, positions=2))
    assert replay.num_positions == 2
    rows = {int(r) for r in replay.sample(200, 0, "a").positions}
    assert rows == {0, 1}
    b = replay.targets(np.array([1]), 0, "a")
    assert np.allclose(b.target_values[0], [2 + G * 3 + G**2 * 13, 3 + G * 4 + G**2 * 14, 4 + G * 5 + G**2 * 15])
    assert np.allclose(b.value_weights[0], 1)


def test_two_segments_do_not_leak_into_each_other():
    replay = _replay()
    replay.insert(_segment([1, 2], terminated=True, seq=0))
    replay.insert(_segment([7, 8, 9], terminated=True, seq=1))
    b = replay.targets(np.array([1]), 0, "a")
    assert np.allclose(b.target_values[0], [2, 0, 0])
    assert np.allclose(b.target_rewards[0], [2, 0])


def test_eviction_drops_oldest_segments():
    replay = Replay(SPEC, capacity=5, discount=G, unroll_steps=1, td_steps=1, rng=np.random.default_rng(0))
    for seq in range(4):
        replay.insert(_segment([1, 1, 1], terminated=True, seq=seq))
    assert replay.num_positions <= 5 and replay.evicted_positions == 12 - replay.num_positions
    batch = replay.sample(64, 0, "a")
    assert replay.num_positions == 3 and batch.obs.min() >= 300  # only the newest segment (seq 3) remains


def test_two_player_targets_flip_the_sign_of_the_other_players_rewards():
    replay = _replay(unroll=1, td=3)
    # players alternate 0, 1, 0, 1; o_4 is terminal, to move: 0
    replay.insert(_segment([1, 2, 3, 4], terminated=True, to_play=[0, 1, 0, 1, 0]))
    b = replay.targets(np.array([0]), 0, "a")
    # seen from player 0 at position 0: r0 - G r1 + G^2 r2, then o_3's value (13, player 1's) with -G^3
    assert np.allclose(b.target_values[0, 0], 1 - G * 2 + G**2 * 3 - G**3 * 13)
    # from player 1 at position 1: r1 - G r2 + G^2 r3, window reaches the terminal o_4: no bootstrap
    assert np.allclose(b.target_values[0, 1], 2 - G * 3 + G**2 * 4)


def test_batches_carry_the_unroll_observations_and_bootstraps_only_when_asked():
    replay = _replay()
    replay.insert(_segment([1, 2, 3, 4, 5, 6], terminated=True))
    plain = replay.targets(np.array([1]), 0, "a")
    assert plain.unroll_obs is None and plain.bootstrap_obs is None and plain.extras == ()
    b = replay.targets(np.array([1]), 0, "a", extras=(UNROLL_OBS, BOOTSTRAPS))
    assert set(b.extras) == {UNROLL_OBS, BOOTSTRAPS}
    assert np.array_equal(b.unroll_obs[0, :, 0], [2, 3])                 # o_2, o_3: after each of the 2 actions
    assert np.array_equal(b.bootstrap_obs[0, :, 0], [3, 4, 5])           # o_{k+2}: 2 TD steps on
    assert np.allclose(b.value_partials[0], [2 + G * 3, 3 + G * 4, 4 + G * 5])
    assert np.allclose(b.bootstrap_discounts[0], G**2)
    # the stored-value targets are exactly partial + discount * stored value of the bootstrap observation
    assert np.allclose(b.target_values[0], b.value_partials[0] + b.bootstrap_discounts[0] * (10 + np.array([3, 4, 5])))
    b.validate(SPEC)


def test_batches_carry_the_player_to_move_and_the_played_actions():
    replay = _replay(unroll=2, td=1)
    replay.insert(_segment([1, 2, 3], terminated=True, to_play=[0, 1, 0, 1]))
    b = replay.targets(np.array([1]), 0, "a")
    assert np.array_equal(b.to_play[0], [1, 0, 1])   # positions 1, 2 and the terminal o_3
    assert b.actions[0, 0] == 1 and b.actions[0, 1] == 0  # actions 1 % 2 and 2 % 2


def test_value_prefix_targets_restart_every_horizon_and_hold_past_the_end():
    """EfficientZero's value prefix targets: the sum of the rewards since the last reset, every 2 steps."""
    replay = Replay(SPEC, capacity=1000, discount=G, unroll_steps=5, td_steps=2, rng=np.random.default_rng(0),
                    value_prefix_horizon=2)
    replay.insert(_segment([1, 2, 3, 4, 5, 6], terminated=True))
    b = replay.targets(np.array([0, 3]), 0, "a")
    # from position 0: rewards 1..5 -> 1, 1+2, 3, 3+4, 5
    assert np.allclose(b.target_rewards[0], [1, 3, 3, 7, 5])
    # from position 3: rewards 4, 5, 6, then none past the terminal end (the prefix holds until its reset)
    assert np.allclose(b.target_rewards[1], [4, 9, 6, 6, 0]) and np.allclose(b.reward_weights[1], 1)
    # the value targets are the same as without the value prefix
    plain = _replay(unroll=5, td=2)
    plain.insert(_segment([1, 2, 3, 4, 5, 6], terminated=True))
    assert np.allclose(plain.targets(np.array([0, 3]), 0, "a").target_values, b.target_values)


def test_the_off_policy_correction_shortens_the_td_horizon_of_older_positions():
    """td_steps 3, one step shorter for every 4 replay rows written since a position (at least 1)."""
    replay = Replay(SPEC, capacity=1000, discount=G, unroll_steps=1, td_steps=3, rng=np.random.default_rng(0),
                    off_policy_age=4)
    replay.insert(_segment([1, 2, 3, 4, 5, 6], terminated=False, seq=0))  # rows 0..6
    replay.insert(_segment([1, 2, 3, 4, 5, 6], terminated=False, seq=1))  # rows 7..13; 14 rows written
    # ages 14 and 13 (rows 0, 1): 3 - 3 -> 1 step; ages 4 and 3 (rows 10, 11): 2 and 3 steps
    assert np.array_equal(replay.td_horizons(np.array([0, 1, 10, 11])), [1, 1, 2, 3])
    partial, discount, boot = replay.value_parts(np.array([0, 10]))
    # row 0: r0 then the value of row 1; row 1: r1 then row 2
    assert np.allclose(partial[0], [1, 2]) and np.allclose(discount[0], [G, G]) and np.array_equal(boot[0], [1, 2])
    # row 10 (B's step 3): r3 + G r4, value of row 12; row 11: r4 + G r5 + G^2 r6, then B's final observation
    assert np.allclose(partial[1], [4 + G * 5, 5 + G * 6]) and np.array_equal(boot[1], [12, 13])
    assert np.allclose(discount[1], [G**2, G**2])
    b = replay.targets(np.array([10]), 0, "a")
    assert np.allclose(b.target_values[0], [4 + G * 5 + G**2 * 15, 5 + G * 6 + G**2 * 16])  # values 10 + k


# the pure target maths, without a replay: trajectories after a position t as arrays


def _parts(rewards, to_play, length, horizon, terminated=False, discount=G):
    return targets.value_parts(np.asarray(rewards, np.float32), np.asarray(to_play, np.int8),
                               np.asarray(length, np.int64), np.asarray(horizon, np.int64),
                               np.broadcast_to(np.asarray(terminated, bool), (len(rewards),)), discount=discount)


def test_one_player_windows_discount_the_rewards_then_bootstrap_n_steps_on():
    # K = 2, n = 2, the segment goes on past the trajectory (length 6)
    parts = _parts([[1, 2, 3, 4]], [[-1] * 5], [6], [[2, 2, 2]])
    assert np.allclose(parts.partial, [[1 + G * 2, 2 + G * 3, 3 + G * 4]])
    assert np.allclose(parts.bootstrap_discount, [[G**2] * 3]) and np.array_equal(parts.bootstrap_step, [[2, 3, 4]])


def test_two_player_windows_negate_the_other_players_rewards_and_bootstrap():
    # K = 1, n = 3, players alternate 0, 1, 0, 1, 0; o_4 is the segment's final observation
    rewards, to_play = [[1, 2, 3, 4]], [[0, 1, 0, 1, 0]]
    for terminated in (True, False):
        parts = _parts(rewards, to_play, [4], [[3, 3]], terminated)
        # from player 0 at t: r0 - G r1 + G^2 r2, then o_3's value (player 1's) with -G^3
        # from player 1 at t+1: r1 - G r2 + G^2 r3, then o_4 (player 0's): -G^3 if cut, nothing if terminated
        assert np.allclose(parts.partial, [[1 - G * 2 + G**2 * 3, 2 - G * 3 + G**2 * 4]])
        assert np.allclose(parts.bootstrap_discount, [[-G**3, 0 if terminated else -G**3]])
        assert np.array_equal(parts.bootstrap_step, [[3, 4]])


def test_a_window_cut_by_the_episodes_end_bootstraps_from_the_final_observation_only_if_truncated():
    # K = 2, n = 3; row 0 ends 3 steps on (the 99s come after the end and count for nothing), row 1 after 1
    rewards, to_play, horizon = [[1, 2, 3, 99, 99], [5, 99, 99, 99, 99]], [[-1] * 6] * 2, [[3] * 3] * 2
    cut = _parts(rewards, to_play, [3, 1], horizon, terminated=False)
    assert np.allclose(cut.partial, [[1 + G * 2 + G**2 * 3, 2 + G * 3, 3], [5, 0, 0]])
    assert np.array_equal(cut.bootstrap_step, [[3, 3, 3], [1, 1, 1]])
    # truncated: the final observation's value closes every window that reaches it; none after the end
    assert np.allclose(cut.bootstrap_discount, [[G**3, G**2, G], [G, 0, 0]])
    ended = _parts(rewards, to_play, [3, 1], horizon, terminated=True)
    assert np.array_equal(ended.partial, cut.partial) and np.allclose(ended.bootstrap_discount, 0)


def test_the_off_policy_horizon_shrinks_with_age_to_at_least_one_step():
    ages = np.array([0, 3, 4, 7, 8, 11, 12, 100])
    assert np.array_equal(targets.td_horizons(ages, td_steps=3, off_policy_age=4), [3, 3, 2, 2, 1, 1, 1, 1])
    assert np.array_equal(targets.td_horizons(ages, td_steps=3), [3] * 8)
    assert targets.td_horizons(ages, td_steps=3, off_policy_age=4).dtype == np.int64
    # the shorter horizon closes the window sooner: 1 step at t, 2 at t+1 (of n = 3)
    parts = _parts([[1, 2, 3, 4]], [[-1] * 5], [10], [[1, 2]])
    assert np.allclose(parts.partial, [[1, 2 + G * 3]]) and np.allclose(parts.bootstrap_discount, [[G, G**2]])
    assert np.array_equal(parts.bootstrap_step, [[1, 3]])


def test_value_prefixes_sum_the_rewards_since_a_reset_every_h_steps():
    rewards = np.array([[1.0, 2, 3, 4, 5], [1, 1, 1, 1, 1]])
    assert np.array_equal(targets.reward_targets(rewards), rewards)
    assert np.array_equal(targets.reward_targets(rewards, value_prefix_horizon=1), rewards)
    assert np.allclose(targets.reward_targets(rewards, value_prefix_horizon=2), [[1, 3, 3, 7, 5], [1, 2, 1, 2, 1]])
    assert np.allclose(targets.reward_targets(rewards, value_prefix_horizon=3), [[1, 3, 6, 4, 9], [1, 2, 3, 1, 2]])
    assert targets.reward_targets(np.zeros((2, 0)), value_prefix_horizon=3).shape == (2, 0)


def test_intrinsic_coefficients_hand_computed():
    # K = 2, n = 2 (M = 4), two players; row 0 ends 3 steps on, row 1 after 1; value prefixes of horizon 2
    parts = targets.intrinsic_parts(np.array([[0, 1, 0, 1, 0]] * 2), np.array([3, 1]), np.full((2, 3), 2),
                                    discount=G, value_prefix_horizon=2)
    assert np.array_equal(parts.next_weights, [[1, 1, 1, 0], [1, 0, 0, 0]])
    assert np.allclose(parts.value_coefficients[0], [[1, -G, 0, 0], [0, 1, -G, 0], [0, 0, 1, 0]])
    assert np.allclose(parts.value_coefficients[1], [[1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    assert np.allclose(parts.reward_coefficients, [[[1, 0, 0, 0], [1, 1, 0, 0]], [[1, 0, 0, 0], [1, 0, 0, 0]]])
    assert {a.dtype for a in (parts.next_weights, parts.reward_coefficients, parts.value_coefficients)} == {
        np.dtype(np.float32)}


def test_the_target_maths_refuse_trajectories_of_the_wrong_length():
    with pytest.raises(ValueError, match=r"\[B, K\+n\+1\]"):
        _parts([[1, 2]], [[-1, -1]], [5], [[2, 2]])       # to_play must be longer than the K+1 horizons
    with pytest.raises(ValueError, match=r"rewards .* \[B, K\+n\]"):
        _parts([[1, 2, 3]], [[-1] * 3], [5], [[1, 1]])    # one reward per action between observations


def _loop_value_parts(rewards, to_play, length, horizon, terminated, discount):
    """The value targets' parts of one trajectory, written as the loops of their definition."""
    partial, bootstrap, boot = [], [], []
    for k, h in enumerate(horizon):
        if k >= length:
            partial.append(0.0), bootstrap.append(0.0), boot.append(length)
            continue
        seen = [1.0 if to_play[j] == to_play[k] else -1.0 for j in range(len(to_play))]
        partial.append(sum(discount**i * seen[k + i] * rewards[k + i] for i in range(h) if k + i < length))
        step = min(k + h, length)
        last = step == length and terminated
        bootstrap.append(0.0 if last else seen[step] * discount ** (step - k)), boot.append(step)
    return partial, bootstrap, boot


def test_value_parts_equal_their_definition_on_random_trajectories():
    rng = np.random.default_rng(0)
    for _ in range(100):
        k_steps, n = int(rng.integers(0, 5)), int(rng.integers(1, 6))
        b, m = 4, k_steps + n
        rewards = rng.normal(size=(b, m)).astype(np.float32)
        to_play = rng.integers(0, 2, (b, m + 1)) if rng.random() < 0.5 else np.full((b, m + 1), -1)
        length, terminated = rng.integers(1, m + 3, b), rng.random(b) < 0.5
        horizon = rng.integers(1, n + 1, (b, k_steps + 1))
        discount = float(rng.choice([0.9, 0.997, 1.0]))
        parts = targets.value_parts(rewards, to_play, length, horizon, terminated, discount=discount)
        for row in range(b):
            partial, bootstrap, boot = _loop_value_parts(rewards[row], to_play[row], length[row], horizon[row],
                                                         terminated[row], discount)
            assert np.allclose(parts.partial[row], partial, atol=1e-6)
            assert np.allclose(parts.bootstrap_discount[row], bootstrap)
            inside = np.arange(k_steps + 1) < length[row]
            assert np.array_equal(parts.bootstrap_step[row][inside], np.array(boot)[inside])
        coefficients = targets.intrinsic_parts(to_play, length, horizon, discount=discount).value_coefficients
        counted = np.where(np.arange(m) < length[:, None], rewards, 0.0)
        assert np.allclose(np.einsum("bkm,bm->bk", coefficients, counted), parts.partial, atol=1e-5)


def _random_segment(rng, seq, two_players):
    t = int(rng.integers(1, 10))
    return Segment(
        sender="c", collector_id="c", seq=seq, model_version=0,
        obs=rng.normal(size=(t + 1, 1)).astype(np.float32), actions=rng.integers(0, 2, t),
        rewards=rng.normal(size=t).astype(np.float32), root_values=rng.normal(size=t + 1).astype(np.float32),
        policies=np.tile(np.array([0.25, 0.75], np.float32), (t, 1)), legal_masks=np.ones((t, 2), bool),
        incarnation=0, to_play=(rng.integers(0, 2, t + 1) if two_players else np.full(t + 1, -1)).astype(np.int8),
        num_positions=int(rng.integers(1, t + 1)), terminated=bool(rng.random() < 0.5))


@pytest.mark.parametrize("seed", range(6))
def test_the_replays_targets_are_the_pure_maths_of_the_rows_it_gathers(seed):
    """Random replays (two players or one, terminated and cut episodes, value prefixes, the off-policy
    correction): every target of a sampled batch is the pure functions' on the rows gathered by hand."""
    rng = np.random.default_rng(seed)
    k_steps, n, prefix, age = int(rng.integers(0, 5)), int(rng.integers(1, 5)), seed % 3, (0, 3)[seed % 2]
    replay = Replay(SPEC, capacity=40, discount=G, unroll_steps=k_steps, td_steps=n, rng=np.random.default_rng(seed),
                    value_prefix_horizon=prefix, off_policy_age=age)
    for seq in range(30):
        replay.insert(_random_segment(rng, seq, two_players=seed < 3))
    batch = replay.sample(32, 0, "a", extras=(BOOTSTRAPS, NEXT_OBS))
    written = replay.lap * replay.rows + replay.head
    for b, start in enumerate(batch.positions % replay.rows):
        end = int(replay.end[start])
        rows = np.array([min(start + j, end) for j in range(k_steps + n + 1)])   # o_t .. o_{t+K+n}
        length = np.array([end - start])
        horizon = targets.td_horizons(written - replay.ids[rows[None, :k_steps + 1]], td_steps=n, off_policy_age=age)
        parts = targets.value_parts(replay.rewards[rows[None, :-1]], replay.to_play[rows[None]], length, horizon,
                                    replay.terminated[[start]], discount=G)
        boot = start + parts.bootstrap_step[0]
        values = parts.partial[0] + parts.bootstrap_discount[0] * replay.values[boot]
        assert np.allclose(batch.target_values[b], values, rtol=1e-6, atol=1e-6)
        assert np.allclose(batch.value_partials[b], parts.partial[0], rtol=1e-6, atol=1e-6)
        assert np.allclose(batch.bootstrap_discounts[b], parts.bootstrap_discount[0])
        assert np.array_equal(batch.bootstrap_obs[b], replay.obs[boot])
        acted = np.arange(k_steps) < length[0]
        rewards = targets.reward_targets(np.where(acted, replay.rewards[rows[:k_steps]], 0.0)[None],
                                         value_prefix_horizon=prefix)
        assert np.allclose(batch.target_rewards[b], rewards[0], rtol=1e-6, atol=1e-6)
        intrinsic = targets.intrinsic_parts(replay.to_play[rows[None]], length, horizon, discount=G,
                                            value_prefix_horizon=prefix)
        assert np.array_equal(batch.next_obs[b], replay.obs[rows[1:]])
        assert np.array_equal(batch.next_weights[b], intrinsic.next_weights[0])
        assert np.array_equal(batch.reward_coefficients[b], intrinsic.reward_coefficients[0])
        assert np.array_equal(batch.value_coefficients[b], intrinsic.value_coefficients[0])
