"""The Python reference search on models whose answer is known."""

import numpy as np

from zenzero.search import SearchParams, dirichlet_noise, sample_actions, search, visit_policy


def bandit(arm_rewards: np.ndarray):
    """A model of a one-step bandit: latent [arm taken + 1] (0 at the root); reward of the arm, then 0."""
    batch, arms = arm_rewards.shape

    def recurrent(latent, actions):
        at_root = latent[:, 0] == 0
        reward = np.where(at_root, arm_rewards[np.arange(len(actions)) % batch, actions], 0.0)
        next_latent = np.stack([actions + 1.0, latent[:, 1]], axis=1).astype(np.float32)
        return next_latent, reward, np.zeros((len(actions), arms)), np.zeros(len(actions))

    return recurrent


def test_bandit_best_arm_gets_the_most_visits():
    rng = np.random.default_rng(0)
    arm_rewards = rng.uniform(0, 1, size=(64, 5))
    root_latent = np.stack([np.zeros(64), np.arange(64)], axis=1).astype(np.float32)
    result = search(root_latent, np.zeros((64, 5)), np.zeros(64), np.ones((64, 5), bool), bandit(arm_rewards),
                    SearchParams(num_simulations=50, discount=1.0))
    assert np.array_equal(result.visit_counts.argmax(1), arm_rewards.argmax(1))
    assert (result.visit_counts.sum(1) == 50).all()
    # the root value is a visit-weighted mean of arm rewards: below the best, above the mean
    assert (result.root_values <= arm_rewards.max(1) + 1e-9).all()
    assert (result.root_values >= arm_rewards.mean(1)).all()


def test_illegal_root_actions_are_never_visited():
    arm_rewards = np.array([[0.1, 0.9, 0.5, 0.2]])
    legal = np.array([[True, False, True, True]])
    result = search(np.zeros((1, 2), np.float32), np.zeros((1, 4)), np.zeros(1), legal, bandit(arm_rewards),
                    SearchParams(num_simulations=30, discount=1.0))
    assert result.visit_counts[0, 1] == 0
    assert result.visit_counts[0].argmax() == 2


def test_deeper_reward_is_found_through_the_tree():
    """Two actions: action 1 gives 0 now but 1 at the next step; action 0 gives 0.5 once."""

    def recurrent(latent, actions):
        depth = latent[:, 0]
        first = latent[:, 1]
        branch = np.where(depth == 0, actions, first)
        reward = np.where((depth == 0) & (actions == 0), 0.5, np.where((depth == 1) & (branch == 1), 1.0, 0.0))
        return np.stack([depth + 1, branch], axis=1).astype(np.float32), reward, np.zeros((len(actions), 2)), np.zeros(len(actions))

    result = search(np.zeros((1, 2), np.float32), np.zeros((1, 2)), np.zeros(1), np.ones((1, 2), bool), recurrent,
                    SearchParams(num_simulations=40, discount=0.99))
    assert result.visit_counts[0].argmax() == 1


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
