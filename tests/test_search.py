"""Search on problems whose answer is known, with the C++ core and the Python reference."""

from __future__ import annotations

import numpy as np
import pytest

from zenzero.games import TicTacToe
from zenzero.games.opponents import PerfectPlayer
from zenzero.models.protocol import AfterstateOutput, PredictionOutput, RecurrentOutput, RootOutput
from zenzero.search import (
    SearchParams,
    SearchTrees,
    alphazero_search,
    dirichlet_noise,
    muzero_search,
    sample_actions,
    stochastic_search,
    visit_policy,
)

IMPLEMENTATIONS = ["core", "reference"]


def bandit(arm_rewards: np.ndarray):
    """A learned-model stand-in for B one-step bandits: latent [depth marker, bandit index]."""
    arms = arm_rewards.shape[1]

    def recurrent(latent, actions):
        at_root = latent[:, 0] == 0
        reward = np.where(at_root, arm_rewards[latent[:, 1].astype(int), actions], 0.0)
        next_latent = np.stack([actions + 1.0, latent[:, 1]], axis=1).astype(np.float32)
        return RecurrentOutput(next_latent, reward, np.zeros((len(actions), arms)), np.zeros(len(actions)))

    return recurrent


def _roots(batch: int) -> np.ndarray:
    return np.stack([np.zeros(batch), np.arange(batch)], axis=1).astype(np.float32)


def _muzero(latent, logits, values, legal, recurrent_fn, params, **kwargs):
    """muzero_search from the roots' latent, logits and values."""
    return muzero_search(RootOutput(latent, logits, values), legal, recurrent_fn, params, **kwargs)


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_bandit_best_arm_gets_the_most_visits(implementation):
    rng = np.random.default_rng(0)
    arm_rewards = rng.uniform(0, 1, size=(64, 5))
    result = _muzero(_roots(64), np.zeros((64, 5), np.float32), np.zeros(64, np.float32), np.ones((64, 5), bool),
                           bandit(arm_rewards), SearchParams(num_simulations=50, discount=1.0),
                           implementation=implementation)
    assert np.array_equal(result.visit_counts.argmax(1), arm_rewards.argmax(1))
    assert (result.visit_counts.sum(1) == 50).all()
    assert np.allclose(result.q_values, arm_rewards)  # every arm visited; Q is its reward
    assert (result.root_values <= arm_rewards.max(1) + 1e-9).all()
    assert (result.root_values >= arm_rewards.mean(1)).all()


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_q_range_floor_keeps_tiny_q_differences_from_deciding_the_visits(implementation):
    """pUCT's min-max normalisation stretches any Q range to [0, 1]: arms 1e-4 apart are visited as arms 0.2
    apart. A floor above the range leaves the uniform prior in charge; below it, it changes nothing."""

    def visits(arm_rewards, floor):
        result = _muzero(_roots(1), np.zeros((1, 5), np.float32), np.zeros(1, np.float32), np.ones((1, 5), bool),
                         bandit(np.array([arm_rewards])), SearchParams(num_simulations=50, discount=1.0,
                                                                       q_range_floor=floor),
                         implementation=implementation)
        return result.visit_counts[0]

    tiny, wide = [0.0, 1e-4, 2e-4, 3e-4, 4e-4], [0.0, 0.2, 0.4, 0.6, 0.8]
    assert np.array_equal(visits(tiny, 0.0), visits(wide, 0.0))  # the same ranks, the same visits
    assert visits(tiny, 0.0)[4] >= 30
    # floor 0.01: Q spread over [0, 0.04] of the score, against the prior term's pb_c * 0.2 / (1 + n)
    assert visits(tiny, 0.01).max() - visits(tiny, 0.01).min() <= 2
    assert (visits(tiny, 1.0) == 10).all()  # the floor far above the range: the uniform prior alone
    assert np.array_equal(visits(wide, 0.01), visits(wide, 0.0))  # a range above the floor: unchanged


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_the_first_simulation_follows_the_prior_not_the_slot_order(implementation):
    # with the root's visit count 0 in pUCT's sqrt(N), the prior term of every child is 0 and the first
    # simulation would go to the first legal slot whatever the prior; one simulation must pick the likeliest
    logits = np.log(np.array([[0.1, 0.2, 0.7], [0.6, 0.3, 0.1], [0.2, 0.5, 0.3]], np.float32))
    legal = np.array([[True, True, True], [False, True, True], [True, True, False]])
    result = _muzero(_roots(3), logits, np.zeros(3, np.float32), legal, bandit(np.zeros((3, 3))),
                     SearchParams(num_simulations=1), implementation=implementation)
    assert result.visit_counts.argmax(1).tolist() == [2, 1, 1]
    assert (result.visit_counts.sum(1) == 1).all()


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_illegal_root_actions_are_never_visited(implementation):
    arm_rewards = np.array([[0.1, 0.9, 0.5, 0.2]])
    legal = np.array([[True, False, True, True]])
    result = _muzero(_roots(1), np.zeros((1, 4), np.float32), np.zeros(1, np.float32), legal,
                           bandit(arm_rewards), SearchParams(num_simulations=30, discount=1.0),
                           implementation=implementation)
    assert result.visit_counts[0, 1] == 0 and result.visit_counts[0].argmax() == 2


def test_gumbel_beats_puct_with_few_simulations():
    """Gumbel MuZero with 2-8 simulations picks the best of 16 arms more often than pUCT (by 0.13-0.17 here);
    with the Gumbel noise that collectors sample it still beats the prior's own pick, and is about even
    with pUCT (from 0.05 worse to 0.04 better here: sampling gives up some of the best arm for exploration)."""
    batch, arms = 4000, 16
    rng = np.random.default_rng(1)
    arm_rewards = rng.uniform(0, 1, (batch, arms))
    logits = (2 * arm_rewards + rng.normal(size=(batch, arms))).astype(np.float32)  # informative, noisy priors
    best = arm_rewards.argmax(1)
    args = (_roots(batch), logits, np.zeros(batch, np.float32), np.ones((batch, arms), bool), bandit(arm_rewards))
    prior = (logits.argmax(1) == best).mean()
    for sims in range(2, 9):
        puct = _muzero(*args, SearchParams(num_simulations=sims, discount=1.0))
        rates = {"puct": (puct.visit_counts.argmax(1) == best).mean()}
        for scale in (1.0, 0.0):
            gumbel = (rng.gumbel(size=(batch, arms)) * scale).astype(np.float32)
            result = _muzero(*args, SearchParams(num_simulations=sims, discount=1.0, gumbel=True), gumbel=gumbel)
            rates[scale] = (result.action == best).mean()
        assert rates[1.0] > prior + 0.03, (sims, rates)
        assert rates[0.0] > rates["puct"] + 0.1, (sims, rates)


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_gumbel_improved_policy_is_a_distribution_favouring_the_best_arm(implementation):
    rng = np.random.default_rng(3)
    arm_rewards = rng.uniform(0, 1, (32, 6))
    result = _muzero(_roots(32), np.zeros((32, 6), np.float32), np.zeros(32, np.float32), np.ones((32, 6), bool),
                           bandit(arm_rewards), SearchParams(num_simulations=24, discount=1.0, gumbel=True),
                           gumbel=rng.gumbel(size=(32, 6)).astype(np.float32), implementation=implementation)
    assert np.allclose(result.policy.sum(1), 1.0)
    assert (result.policy.argmax(1) == arm_rewards.argmax(1)).mean() > 0.9


PROBS = np.array([0.05, 0.1, 0.15, 0.2, 0.3, 0.2])  # a loaded die
FACES = np.arange(1, 7, dtype=np.float64)


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_stochastic_search_gets_the_expected_value_of_a_dice_game(implementation):
    """Action 0 rolls the die and pays the face; action 1 pays 3 for sure; then the game is over."""

    # latent [phase, action]: phase 0 at the root, 1 after its action, 9 once the game is over
    def afterstate(latent, actions):
        first = latent[:, 0] == 0
        roll = first & (actions == 0)
        logits = np.where(roll[:, None], np.log(PROBS)[None, :], np.where(np.arange(6) == 0, 0.0, -np.inf))
        phase = np.where(first, 1.0, 9.0)
        return AfterstateOutput(np.stack([phase, actions], 1).astype(np.float32), logits, np.zeros(len(actions)))

    def dynamics(afterstate_latent, outcomes):
        paid = afterstate_latent[:, 0] == 1
        reward = np.where(paid, np.where(afterstate_latent[:, 1] == 0, FACES[outcomes], 3.0), 0.0)
        next_latent = np.stack([np.full(len(outcomes), 9.0), np.zeros(len(outcomes))], 1).astype(np.float32)
        return RecurrentOutput(next_latent, reward, np.zeros((len(outcomes), 2)), np.zeros(len(outcomes)))

    root = RootOutput(np.zeros((1, 2), np.float32), np.zeros((1, 2), np.float32), np.zeros(1, np.float32))
    result = stochastic_search(root, np.ones((1, 2), bool), afterstate, dynamics, 6,
                               SearchParams(num_simulations=200, discount=1.0), implementation=implementation)
    # the model says nothing of the value (0 everywhere): the expectation comes from the outcomes searched
    expected = float(PROBS @ FACES)
    assert abs(result.q_values[0, 0] - expected) <= 0.01 * expected
    assert result.q_values[0, 1] < result.q_values[0, 0]
    assert result.visit_counts[0].argmax() == 0


PERFECT = PerfectPlayer()


def _forced_win_positions() -> list[TicTacToe]:
    seen, out, frontier = set(), [], [TicTacToe()]
    while frontier:
        game = frontier.pop()
        if game.key() in seen or game.is_terminal():
            continue
        seen.add(game.key())
        if PERFECT.value(game) == 1.0:
            out.append(game)
        for action in np.flatnonzero(game.legal_mask()):
            child = game.clone()
            child.step(int(action))
            frontier.append(child)
    return out


def _exact_evaluator(games):
    values = np.array([PERFECT.value(g) for g in games], np.float32)
    return PredictionOutput(np.zeros((len(games), 9), np.float32), values)


@pytest.mark.parametrize("gumbel", [False, True])
def test_alphazero_with_exact_values_never_gives_up_a_forced_win(gumbel):
    positions = _forced_win_positions()
    assert len(positions) > 1000
    params = SearchParams(num_simulations=32, discount=1.0, gumbel=gumbel, max_considered=9)
    result = alphazero_search(positions, _exact_evaluator, params)
    actions = result.action if gumbel else result.visit_counts.argmax(1)
    for game, action in zip(positions, actions):
        child = game.clone()
        child.step(int(action))
        assert -PERFECT.value(child) == 1.0, (game.render(), action)


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_alphazero_terminal_outcomes_are_backed_up_with_the_right_sign(implementation):
    # x to move can win at once in cell 2; every other move lets o win or draw
    game = TicTacToe.from_string("xx.oo....")
    result = alphazero_search([game], lambda gs: PredictionOutput(np.zeros((len(gs), 9), np.float32),
                                                                  np.zeros(len(gs), np.float32)),
                              SearchParams(num_simulations=60, discount=1.0), implementation=implementation)
    assert result.visit_counts[0].argmax() == 2
    assert result.q_values[0, 2] == 1.0


BAD_INPUTS = [
    ("logits", dict(logits=np.zeros((2, 3), np.float64)), "logits: expected dtype float32"),
    ("logits", dict(logits=np.zeros((2, 4), np.float32)), "logits: expected shape (2, 3)"),
    ("logits", dict(logits=np.array([[0, np.nan, 0], [0, 0, 0]], np.float32)), "logits: contains NaN"),
    ("values", dict(values=np.array([0, np.inf], np.float32)), "values: contains NaN or infinite"),
    ("values", dict(values=[0.0, 0.0]), "values: expected a numpy array"),
    ("legal", dict(legal=np.ones((2, 3), np.int8)), "legal: expected dtype bool"),
    ("legal", dict(legal=np.zeros((2, 3), bool)), "legal: every root needs at least one legal action"),
    ("to_play", dict(to_play=np.array([0, 5], np.int8)), "to_play: expected -1"),
]


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
@pytest.mark.parametrize("name, change, message", BAD_INPUTS)
def test_bad_input_raises_value_error_naming_the_argument(implementation, name, change, message):
    trees = SearchTrees(2, 3, SearchParams(num_simulations=4), implementation=implementation)
    args = dict(logits=np.zeros((2, 3), np.float32), values=np.zeros(2, np.float32), legal=np.ones((2, 3), bool),
                to_play=np.full(2, -1, np.int8))
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        trees.reset(**{**args, **change})


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_bad_expand_input_and_misuse_raise_value_error(implementation):
    trees = SearchTrees(2, 3, SearchParams(num_simulations=1), implementation=implementation)
    with pytest.raises(ValueError, match="traverse: no simulation left"):
        trees.traverse()
    trees.reset(np.zeros((2, 3), np.float32), np.zeros(2, np.float32), np.ones((2, 3), bool))
    trees.traverse()
    with pytest.raises(ValueError, match="rewards: contains NaN"):
        trees.expand(np.zeros((2, 3), np.float32), np.zeros(2, np.float32), np.array([np.nan, 0], np.float32))
    with pytest.raises(ValueError, match="terminal: expected dtype bool"):
        trees.expand(np.zeros((2, 3), np.float32), np.zeros(2, np.float32), np.zeros(2, np.float32),
                     terminal=np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="batch: expected an integer >= 1"):
        SearchTrees(0, 3, SearchParams(), implementation=implementation)


def test_the_compiled_core_rejects_misuse_without_crashing():
    from zenzero.search import _core

    batch = _core.Batch(2, 3, 4, 1.0, 1.25, 19652.0, False, 16, 50.0, 0.1, False, False)
    with pytest.raises(ValueError, match="traverse: no simulation left"):
        batch.traverse()  # before any reset
    with pytest.raises(ValueError, match="results: call reset first"):
        batch.results()
    with pytest.raises(ValueError, match=r"logits: expected shape \(2, 3\), got \(2, 4\)"):
        batch.reset(np.zeros((2, 4), np.float32), np.zeros(2, np.float32), np.ones((2, 3), bool), np.zeros(2, np.int8))
    with pytest.raises(ValueError, match="logits: expected dtype float32, got float64"):
        batch.reset(np.zeros((2, 3)), np.zeros(2, np.float32), np.ones((2, 3), bool), np.zeros(2, np.int8))
    batch.reset(np.zeros((2, 3), np.float32), np.zeros(2, np.float32), np.ones((2, 3), bool), np.zeros(2, np.int8))
    with pytest.raises(ValueError, match="expand: call traverse first"):
        batch.expand(np.zeros((2, 3), np.float32), np.zeros(2, np.float32), np.zeros(2, np.float32))
    batch.traverse()
    with pytest.raises(ValueError, match="legal: expected dtype bool, got int64"):
        batch.expand(np.zeros((2, 3), np.float32), np.zeros(2, np.float32), np.zeros(2, np.float32),
                     np.ones((2, 3), np.int64))


def test_noise_and_sampling_helpers():
    rng = np.random.default_rng(1)
    legal = np.array([[True, False, True], [True, True, True]])
    noise = dirichlet_noise(rng, legal, 0.3)
    assert np.allclose(noise.sum(1), 1) and noise[0, 1] == 0
    counts = np.array([[0, 10, 30], [5, 0, 0]])
    assert np.allclose(visit_policy(counts), [[0, 0.25, 0.75], [1, 0, 0]])
    assert np.allclose(visit_policy(counts, 0.5), [[0, 0.1, 0.9], [1, 0, 0]])
    draws = np.stack([sample_actions(rng, counts, 1.0) for _ in range(4000)])
    assert set(draws[:, 1]) == {0} and 0.70 < (draws[:, 0] == 2).mean() < 0.80 and not (draws[:, 0] == 0).any()


def test_discrete_sampler_merges_draws_and_corrects_for_temperature():
    from zenzero.search import DiscreteSampler

    rng = np.random.default_rng(0)
    logits = np.log(np.array([[0.7, 0.2, 0.1]]))
    actions, prior_logits, legal = DiscreteSampler(k=4000, temperature=1.0).sample(logits, rng)
    m = legal[0].sum()
    assert m == 3 and sorted(actions[0, :m]) == [0, 1, 2]
    priors = np.exp(prior_logits[0, :m]) / np.exp(prior_logits[0, :m]).sum()
    assert np.allclose(priors[np.argsort(actions[0, :m])], [0.7, 0.2, 0.1], atol=0.03)  # beta_hat ~ pi
    # sampling flatter (temperature 4) and correcting by pi / beta gives the policy back
    actions, prior_logits, legal = DiscreteSampler(k=4000, temperature=4.0).sample(logits, rng)
    priors = np.exp(prior_logits[0, :3]) / np.exp(prior_logits[0, :3]).sum()
    assert np.allclose(priors[np.argsort(actions[0, :3])], [0.7, 0.2, 0.1], atol=0.03)


def test_factored_sampler_draws_tuples():
    from zenzero.search import FactoredSampler

    rng = np.random.default_rng(0)
    logits = np.zeros((5, 2 * 3))
    actions, prior_logits, legal = FactoredSampler(k=8, dims=2, bins=3).sample(logits, rng)
    assert actions.shape == (5, 8, 2) and ((actions >= 0) & (actions < 3)).all()
    for i in range(5):
        used = {tuple(a) for a in actions[i, legal[i]]}
        assert len(used) == legal[i].sum()  # one slot per distinct tuple


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_sampled_search_finds_the_best_sampled_continuous_action(implementation):
    from zenzero.search import GaussianSampler, sampled_search

    batch, dims = 200, 2
    rng = np.random.default_rng(5)
    target = rng.uniform(-1, 1, (batch, dims)).astype(np.float32)

    def recurrent(latent, actions):  # latent [depth, bandit index]; reward -|a - target|^2 once
        at_root = latent[:, 0] == 0
        reward = np.where(at_root, -((actions - target[latent[:, 1].astype(int)]) ** 2).sum(-1), 0.0)
        next_latent = np.stack([np.ones(len(latent)), latent[:, 1]], 1).astype(np.float32)
        return RecurrentOutput(next_latent, reward, np.zeros((len(latent), 2 * dims)), np.zeros(len(latent)))

    root = RootOutput(_roots(batch), np.zeros((batch, 2 * dims)), np.zeros(batch, np.float32))
    result, root_actions = sampled_search(root, recurrent, GaussianSampler(k=8, low=[-1.0] * dims, high=[1.0] * dims),
                                          SearchParams(num_simulations=40, discount=1.0),
                                          rng, implementation=implementation)
    rewards = -((root_actions - target[:, None, :]) ** 2).sum(-1)
    chosen = result.visit_counts.argmax(1)
    assert (chosen == rewards.argmax(1)).mean() > 0.9


def _chain(with_prefix: bool, arms: int = 3):
    """A learned-model stand-in with rewards at every step, exact in float32: latent [state] (with a value
    prefix [state, prefix since the last reset], the prefix returned in place of the reward)."""

    def step(state, actions):
        nxt = (state * 3 + actions + 1) % 97
        reward = ((state + actions) % 5) / 4.0
        logits = np.stack([(nxt + a) % 3 for a in range(arms)], axis=1).astype(np.float32)
        return nxt, reward, logits, (nxt % 7) / 8.0

    def recurrent(latent, actions):
        nxt, reward, logits, value = step(latent[:, 0], actions)
        return RecurrentOutput(nxt[:, None].astype(np.float32), reward, logits, value)

    def recurrent_prefix(latent, actions, reset):
        nxt, reward, logits, value = step(latent[:, 0], actions)
        prefix = np.where(reset, 0.0, latent[:, 1]) + reward
        return RecurrentOutput(np.stack([nxt, prefix], axis=1).astype(np.float32), prefix, logits, value)

    return recurrent_prefix if with_prefix else recurrent


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
@pytest.mark.parametrize("horizon", [1, 2, 3])
def test_a_value_prefix_model_searches_as_its_per_step_rewards_do(implementation, horizon):
    """The search's value-prefix mode with the loop's memory resets recovers each step's reward as the
    prefix's difference from its parent's (or the prefix itself below a reset): the same search as the
    per-step rewards give."""
    batch, arms = 16, 3
    states = np.arange(batch, dtype=np.float32)[:, None]
    logits, values = np.zeros((batch, arms), np.float32), np.zeros(batch, np.float32)
    legal = np.ones((batch, arms), bool)
    plain = _muzero(states, logits, values, legal, _chain(False), SearchParams(num_simulations=40),
                    implementation=implementation)
    prefixed = _muzero(np.concatenate([states, np.zeros_like(states)], axis=1), logits, values, legal, _chain(True),
                       SearchParams(num_simulations=40, value_prefix_horizon=horizon), implementation=implementation)
    assert np.array_equal(plain.visit_counts, prefixed.visit_counts)
    assert np.allclose(plain.root_values, prefixed.root_values, atol=1e-6)
    assert np.allclose(plain.q_values, prefixed.q_values, atol=1e-6)
