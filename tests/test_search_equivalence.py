"""The C++ core against its Python twin, step by step, on seeded random cases of every variant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zenzero.search import SearchParams, SearchTrees

VARIANTS = ["muzero", "value_prefix", "gumbel", "sampled", "stochastic", "alphazero"]
CASES = 400  # seeded cases per variant, each up to 64 trees of up to 16 simulations (1,000 took 131 s of the suite)
LEAF_FIELDS = ("leaf_parent", "leaf_slot", "new_node", "needs_eval", "parent_chance", "depth")


def _legal(rng, shape, p):
    legal = rng.random(shape) < p
    legal[np.arange(shape[0]), rng.integers(0, shape[1], shape[0])] = True
    return legal


def run_case(variant: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    batch = int(round(math.exp(rng.uniform(0, math.log(64)))))
    width = int(rng.integers(2, 65))
    sims = int(rng.integers(1, 17))
    params = SearchParams(num_simulations=sims, discount=float(rng.choice([1.0, 0.997, 0.9])),
                          pb_c_init=float(rng.uniform(0.5, 2.0)), pb_c_base=float(rng.choice([19652.0, 50.0])),
                          gumbel=variant == "gumbel" or (variant == "alphazero" and bool(rng.random() < 0.3)),
                          max_considered=int(rng.integers(1, 17)), maxvisit_init=50.0, value_scale=0.1,
                          value_prefix_horizon=int(rng.integers(1, 6)) if variant == "value_prefix" else 0,
                          q_range_floor=float(rng.choice([0.0, 0.01, 1.0])))
    stochastic = variant == "stochastic"
    core = SearchTrees(batch, width, params, stochastic=stochastic, implementation="core")
    ref = SearchTrees(batch, width, params, stochastic=stochastic, implementation="reference")
    scale = rng.uniform(0.1, 3.0)
    root_legal = _legal(rng, (batch, width), rng.uniform(0.2, 1.0))
    logits = (rng.normal(size=(batch, width)) * scale).astype(np.float32)
    values = rng.normal(size=batch).astype(np.float32)
    to_play = rng.integers(-1, 2, size=batch).astype(np.int8)
    gumbel = rng.gumbel(size=(batch, width)).astype(np.float32) if params.gumbel else None
    for trees in (core, ref):
        trees.reset(logits, values, root_legal, to_play, gumbel)
    for _ in range(sims):
        for trees in (core, ref):
            trees.traverse()
        for name in LEAF_FIELDS:
            assert np.array_equal(getattr(core, name), getattr(ref, name)), (variant, seed, name)
        if variant == "alphazero":
            assert np.array_equal(core.path_slots(sims + 1), ref.path_slots(sims + 1)), (variant, seed)
        leaf_logits = (rng.normal(size=(batch, width)) * scale).astype(np.float32)
        leaf_values = rng.normal(size=batch).astype(np.float32)
        rewards = rng.normal(size=batch).astype(np.float32)
        legal = (_legal(rng, (batch, width), rng.uniform(0.2, 1.0)) if variant in ("sampled", "stochastic", "alphazero")
                 else None)
        terminal = rng.random(batch) < 0.25 if variant == "alphazero" else None
        reset = rng.random(batch) < 0.3 if variant == "value_prefix" else None
        for trees in (core, ref):
            trees.expand(leaf_logits, leaf_values, rewards, legal, terminal, reset)
    (cv, cr, cq, cp, ca), (rv, rr, rq, rp, ra) = core.results(), ref.results()
    assert np.array_equal(cv, rv), (variant, seed, "visits")
    assert np.allclose(cr, rr, rtol=0, atol=1e-6), (variant, seed, "root values")
    assert np.allclose(cq, rq, rtol=0, atol=1e-6), (variant, seed, "q")
    assert np.allclose(cp, rp, rtol=0, atol=1e-6), (variant, seed, "policy")
    assert np.array_equal(ca, ra), (variant, seed, "action")
    assert (cv.sum(axis=1) <= sims).all() and (cv.sum(axis=1) >= 1).all()


@pytest.mark.parametrize("variant", VARIANTS)
def test_core_matches_reference(variant):
    for seed in range(CASES):
        run_case(variant, seed)
