"""The search loops: traverse (trees) -> one batched network or simulator call (Python) -> expand (trees).

Each variant is a loop over the same `SearchTrees`; they differ only in how a leaf is evaluated, through
the typed outputs of `zenzero.models.protocol`:
- `muzero_search`: a learned model, `recurrent_fn(latent, action[, reset]) -> RecurrentOutput`; MuZero,
  EfficientZero (value prefix) and Gumbel MuZero by `SearchParams`;
- `sampled_search`: K actions sampled per node from the policy (Sampled MuZero; Sampled EfficientZero with a
  value prefix);
- `stochastic_search`: `afterstate_fn -> AfterstateOutput` and `chance_fn -> RecurrentOutput` (Stochastic
  MuZero);
- `alphazero_search`: a real simulator, `game.clone()` and `game.step(action)`, and
  `evaluate_fn(games) -> PredictionOutput` (AlphaZero).
"""

from __future__ import annotations

from typing import Callable, Protocol, Sequence

import numpy as np

from zenzero.games import Game
from zenzero.models.protocol import AfterstateOutput, PredictionOutput, RecurrentOutput, RootOutput
from zenzero.search.trees import SearchTrees
from zenzero.search.types import SearchParams, SearchResult, dirichlet_noise

# recurrent_fn(latent [N, ...], actions [N, *action_shape]) -> the next latents, rewards (or value prefixes),
# policy logits and values; with a value prefix (SearchParams.value_prefix_horizon > 0) muzero_search passes a
# third argument, reset [N] bool: the rows whose value prefix memory restarts at this step
RecurrentFn = Callable[..., RecurrentOutput]


def mix_noise(logits: np.ndarray, legal: np.ndarray, noise: np.ndarray | None, weight: float) -> np.ndarray:
    """Returns float32 logits whose softmax over the legal actions is (1 - w) softmax(logits) + w noise."""
    logits = np.where(legal, logits, -np.inf).astype(np.float64)
    if noise is None:
        return logits.astype(np.float32)
    shifted = np.exp(logits - logits.max(axis=1, keepdims=True))
    priors = shifted / shifted.sum(axis=1, keepdims=True)
    mixed = (1.0 - weight) * priors + weight * noise
    with np.errstate(divide="ignore"):
        return np.where(legal, np.log(np.maximum(mixed, 1e-30)), -np.inf).astype(np.float32)


def _result(trees: SearchTrees) -> SearchResult:
    visits, values, q, policy, action = trees.results()
    return SearchResult(visit_counts=visits, root_values=values, q_values=q, policy=policy, action=action)


def _f32(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float32)


def muzero_search(root: RootOutput, legal: np.ndarray, recurrent_fn: RecurrentFn, params: SearchParams, *,
                  noise: np.ndarray | None = None, gumbel: np.ndarray | None = None, to_play: np.ndarray | None = None,
                  implementation: str | None = None) -> SearchResult:
    """Searches B roots with a learned model: root (latent [B, ...], policy logits [B, A], values [B]),
    legal [B, A] bool; noise [B, A] (Dirichlet, mixed into the root priors), gumbel [B, A] (Gumbel rule),
    to_play [B] int8 for two-player games."""
    batch, width = root.policy_logits.shape
    trees = SearchTrees(batch, width, params, implementation=implementation)
    trees.reset(mix_noise(root.policy_logits, legal, noise, params.dirichlet_weight), _f32(root.value), legal,
                to_play, None if gumbel is None else _f32(gumbel))
    latents = _node_table(root.latent, params.num_simulations)
    horizon = params.value_prefix_horizon
    traverse, expand = trees.traverse, trees.expand
    # No terminal nodes and every interior action legal: simulation s ends at a new leaf in every tree,
    # node s + 1, so its latents fill rows (s + 1) * B .. (s + 2) * B of the table, and leaf_slot is an
    # action (a view that the next traverse overwrites: recurrent_fn must not keep it).
    # With a value prefix, the model's memory restarts below every node at a depth that is a multiple of
    # the horizon, and those nodes are the trees' reset points (their children's rewards are their prefixes).
    for s in range(params.num_simulations):
        traverse()
        if horizon:
            out = recurrent_fn(latents[trees.leaf_parent_row], trees.leaf_slot, (trees.depth - 1) % horizon == 0)
        else:
            out = recurrent_fn(latents[trees.leaf_parent_row], trees.leaf_slot)
        latents[(s + 1) * batch:(s + 2) * batch] = out.latent
        expand(_f32(out.policy_logits), _f32(out.value), _f32(out.reward), None, None,
               (trees.depth % horizon == 0) if horizon else None)
    return _result(trees)


def _node_table(root_latent: np.ndarray, num_simulations: int) -> np.ndarray:
    """Returns the latent of every node, node-major [(num_simulations + 1) * B, D], the roots' filled in."""
    batch = root_latent.shape[0]
    table = np.empty(((num_simulations + 1) * batch, *root_latent.shape[1:]), dtype=root_latent.dtype)
    table[:batch] = root_latent
    return table


class ActionSampler(Protocol):
    def sample(self, policy: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns K sampled actions per row [N, K, ...], their prior logits [N, K] and legal [N, K]."""


def root_noise_mixed(logits: np.ndarray, legal: np.ndarray, rng: np.random.Generator,
                     params: SearchParams) -> np.ndarray:
    """Returns the root's prior logits over its K sampled slots [B, K] with Dirichlet(params.dirichlet_alpha)
    noise over the legal slots mixed in at params.dirichlet_weight (Sampled MuZero's root noise, as pUCT's)."""
    return mix_noise(logits, legal, dirichlet_noise(rng, legal, params.dirichlet_alpha), params.dirichlet_weight)


def sampled_search(root: RootOutput, recurrent_fn: RecurrentFn, sampler: ActionSampler, params: SearchParams,
                   rng: np.random.Generator, *, root_noise: bool = False, to_play: np.ndarray | None = None,
                   implementation: str | None = None) -> tuple[SearchResult, np.ndarray]:
    """Sampled MuZero: each node's children are K actions sampled from its policy (root.policy_logits and
    the recurrent outputs' are the sampler's policy parameters); the trees see their prior logits
    log(beta_hat * pi / beta), at the root with Dirichlet noise mixed in when `root_noise`. Returns
    (SearchResult over the K slots, root actions [B, K, ...])."""
    batch = root.latent.shape[0]
    root_actions, root_logits, root_legal = sampler.sample(root.policy_logits, rng)
    if root_noise:
        root_logits = root_noise_mixed(root_logits, root_legal, rng, params)
    k = root_logits.shape[1]
    trees = SearchTrees(batch, k, params, implementation=implementation)
    trees.reset(_f32(root_logits), _f32(root.value), root_legal, to_play)
    latents = _node_table(root.latent, params.num_simulations)
    actions = _node_table(root_actions, params.num_simulations)  # the K sampled actions of every node
    horizon = params.value_prefix_horizon
    # as in muzero_search, simulation s adds node s + 1 to every tree (each node has a legal slot), and
    # with a value prefix the model's memory restarts below every node at a depth that is a multiple of it
    for s in range(params.num_simulations):
        trees.traverse()
        parents, slots = trees.leaf_parent_row, trees.leaf_slot
        if horizon:
            out = recurrent_fn(latents[parents], actions[parents, slots], (trees.depth - 1) % horizon == 0)
        else:
            out = recurrent_fn(latents[parents], actions[parents, slots])
        latents[(s + 1) * batch:(s + 2) * batch] = out.latent
        node_actions, logits, legal = sampler.sample(out.policy_logits, rng)
        actions[(s + 1) * batch:(s + 2) * batch] = node_actions
        trees.expand(_f32(logits), _f32(out.value), _f32(out.reward), legal=legal,
                     reset=(trees.depth % horizon == 0) if horizon else None)
    return _result(trees), root_actions


def stochastic_search(root: RootOutput, legal: np.ndarray, afterstate_fn: Callable[..., AfterstateOutput],
                      chance_fn: RecurrentFn, num_chances: int, params: SearchParams, *,
                      noise: np.ndarray | None = None, to_play: np.ndarray | None = None,
                      implementation: str | None = None) -> SearchResult:
    """Stochastic MuZero. afterstate_fn(latent, action) gives the afterstate, its C chance logits and its
    value (Q of the action); chance_fn(afterstate, outcome) the next latent, reward, policy logits [N, A]
    and value. Results cover the A actions of the roots."""
    root_logits = root.policy_logits
    batch, num_actions = root_logits.shape
    width = max(num_actions, num_chances)
    pad = width - num_actions
    trees = SearchTrees(batch, width, params, stochastic=True, implementation=implementation)
    priors = mix_noise(root_logits, legal, noise, params.dirichlet_weight)
    trees.reset(np.pad(priors, ((0, 0), (0, pad)), constant_values=-np.inf), _f32(root.value),
                np.pad(legal, ((0, 0), (0, pad))), to_play)
    latents = _node_table(root.latent, params.num_simulations)
    action_legal = np.zeros(width, bool)
    action_legal[:num_actions] = True
    chance_legal = np.zeros(width, bool)
    chance_legal[:num_chances] = True
    for _ in range(params.num_simulations):
        trees.traverse()
        logits = np.full((batch, width), -np.inf, np.float32)
        values = np.zeros(batch, np.float32)
        rewards = np.zeros(batch, np.float32)
        legal_out = np.zeros((batch, width), bool)
        slots = np.maximum(trees.leaf_slot, 0)
        chance_parent = trees.parent_chance & trees.needs_eval
        decision_parent = ~trees.parent_chance & trees.needs_eval
        for rows, is_chance_parent in ((np.flatnonzero(decision_parent), False), (np.flatnonzero(chance_parent), True)):
            if rows.size == 0:
                continue
            parent_latent = latents[trees.leaf_parent_row[rows]]
            if is_chance_parent:
                out = chance_fn(parent_latent, slots[rows])
                logits[rows, :num_actions] = out.policy_logits
                rewards[rows] = out.reward
                legal_out[rows] = action_legal
                latent = out.latent
            else:
                after = afterstate_fn(parent_latent, slots[rows])
                logits[rows, :num_chances] = after.chance_logits
                legal_out[rows] = chance_legal
                latent, out = after.afterstate, after
            values[rows] = out.value
            latents[trees.new_node_row[rows]] = latent
        trees.expand(logits, values, rewards, legal=legal_out)
    result = _result(trees)
    return SearchResult(visit_counts=result.visit_counts[:, :num_actions], root_values=result.root_values,
                        q_values=result.q_values[:, :num_actions], policy=result.policy[:, :num_actions],
                        action=result.action)


def alphazero_search(games: Sequence[Game], evaluate_fn: Callable[[list[Game]], PredictionOutput],
                     params: SearchParams, *, noise: np.ndarray | None = None, gumbel: np.ndarray | None = None,
                     sampler: ActionSampler | None = None, rng: np.random.Generator | None = None,
                     root_noise: bool = False,
                     implementation: str | None = None) -> SearchResult | tuple[SearchResult, np.ndarray]:
    """AlphaZero: every new node is its parent's game, copied, after the action of its slot;
    evaluate_fn(games) gives policy logits [N, A] and values [N] seen from each game's player to move;
    terminal leaves back up their true outcome. With a `sampler` (Sampled AlphaZero), each node's slots are
    K legal actions sampled from its policy (with `root_noise`, Dirichlet noise mixed into the root's K
    priors), and the result is (SearchResult over the K slots, root actions [B, K]); else the slots are the
    actions (and `noise` [B, A] is mixed into the root's priors)."""
    batch = len(games)
    root = evaluate_fn(list(games))
    legal = np.stack([g.acting_mask() for g in games]).astype(bool)  # the root: the moves the agent plays
    to_play = np.array([g.to_play() for g in games], dtype=np.int8)
    num_actions = legal.shape[1]
    node_games: list[Game | None] = [None] * ((params.num_simulations + 1) * batch)  # node-major, node * B + b
    node_games[:batch] = list(games)
    if sampler is None:
        width = num_actions
        root_logits = mix_noise(root.policy_logits, legal, noise, params.dirichlet_weight)
        node_actions = None
    else:
        root_actions, root_logits, legal = _sample_legal(sampler, root.policy_logits, legal, rng)
        if root_noise:
            root_logits = root_noise_mixed(root_logits, legal, rng, params)
        width = root_actions.shape[1]
        node_actions = _node_table(root_actions, params.num_simulations)  # the action of every node's slots
    trees = SearchTrees(batch, width, params, implementation=implementation)
    trees.reset(_f32(root_logits), _f32(root.value), legal, to_play, None if gumbel is None else _f32(gumbel))
    for _ in range(params.num_simulations):
        trees.traverse()
        logits = np.zeros((batch, width), np.float32)
        values = np.zeros(batch, np.float32)
        rewards = np.zeros(batch, np.float32)
        leaf_legal = np.ones((batch, width), bool)
        terminal = np.zeros(batch, bool)
        to_evaluate, leaves = [], []
        for b in np.flatnonzero(trees.needs_eval):
            parent_row, slot = trees.leaf_parent_row[b], int(trees.leaf_slot[b])
            game = node_games[parent_row].clone()
            rewards[b] = game.step(slot if node_actions is None else int(node_actions[parent_row, slot]))
            node_games[trees.new_node_row[b]] = game
            if game.is_terminal():
                terminal[b] = True
                values[b] = game.terminal_value()
            else:
                to_evaluate.append(b)
                leaves.append(game)
        if leaves:
            leaf = evaluate_fn(leaves)
            values[to_evaluate] = leaf.value
            masks = np.stack([g.legal_mask() for g in leaves]).astype(bool)
            if sampler is None:
                logits[to_evaluate] = leaf.policy_logits
                leaf_legal[to_evaluate] = masks
            else:
                actions, logits[to_evaluate], leaf_legal[to_evaluate] = _sample_legal(sampler, leaf.policy_logits,
                                                                                      masks, rng)
                node_actions[trees.new_node_row[to_evaluate]] = actions
        trees.expand(logits, values, rewards, legal=leaf_legal, terminal=terminal)
    result = _result(trees)
    return result if sampler is None else (result, root_actions)


def _sample_legal(sampler: ActionSampler, logits: np.ndarray, legal: np.ndarray, rng: np.random.Generator):
    """Returns K actions per row sampled among the legal ones [N, K], their prior logits and legal slots."""
    return sampler.sample(np.where(legal, logits, -np.inf), rng)
