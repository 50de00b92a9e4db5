"""zenzero's pUCT and Gumbel searches against golden values from mctx, an independent implementation.

tests/fixtures/mctx_golden.json was written once by bench/golden/record_mctx.py (mctx 0.0.71, jax 0.10.2, CPU,
float64; neither is a zenzero dependency, and nothing here imports them). Each problem holds a few roots, their
legal actions, a deterministic model as a table of the nodes mctx expanded (by root and path of actions: prior
logits, value, reward), the settings, and mctx's results. Here the C++ core and the Python reference search
the same model through `muzero_search`, and must give mctx's visit counts exactly and its policies, values and
Q values to 1e-9: a bug that the core and its twin share, which their equivalence test cannot see, shows here.

Where zenzero and mctx differ by convention, the recorder's docstring says how the problems were set up to
agree; in short:
- mctx's root counts its own evaluation as a visit and in its mean value; zenzero's root, as in the MuZero
  pseudocode, does not (pUCT's sqrt(N) takes N = max(k, 1) after k simulations, and the root value is the mean
  of the k returns). mctx ran with a qtransform that accounts for it; the root values are converted here.
- zenzero's pUCT min-max normalises Q over the whole tree with running bounds (the MuZero pseudocode's
  MinMaxStats), and values an unvisited child at its parent's value; mctx's default normalises over a node's
  parent and siblings and values it at the lowest. mctx ran with a qtransform of zenzero's rule over the
  current tree, and the pUCT problems are ones where running bounds and the current tree's agree (edges whose
  Q never changes, or a q_range_floor above every range); on other models the two part.
- mctx's Gumbel rescales the root's completed Q over illegal actions too (imputed with the mixed value), zenzero
  over the legal ones; its problems keep a legal root action unvisited wherever one is illegal, which makes
  that the same. The Gumbel noise is mctx's draw, rounded to float32 for zenzero.
- pUCT's action: mctx draws among the most visited; zenzero takes the first of them (compared where unique).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from zenzero.models.protocol import RecurrentOutput, RootOutput
from zenzero.search import SearchParams, SearchResult, muzero_search

FIXTURE = Path(__file__).parent / "fixtures" / "mctx_golden.json"
GOLDEN = json.loads(FIXTURE.read_text())
PROBLEMS = {problem["name"]: problem for problem in GOLDEN["problems"]}
IMPLEMENTATIONS = ["core", "reference"]
TOLERANCE = 1e-9  # both sides compute in float64 from the same float32 inputs


class TableModel:
    """The fixture's model as a recurrent_fn: a latent is a node's id [N] int64 (the roots' are 0..B-1),
    and a step looks up the child's prior logits, value and reward by the root and path of actions. A child
    that mctx never expanded gets zero logits, value and reward, and is listed in `missing`: the search goes
    on, and the test then shows how its visit counts differ."""

    def __init__(self, problem: dict):
        roots = problem["roots"]
        self.batch, self.width = np.shape(roots["logits"])
        self.paths = [(b, ()) for b in range(self.batch)]  # id -> (root, path)
        self.outputs = [None] * self.batch                # id -> (logits, value, reward); roots: none
        for node in problem["model"]:
            self.paths.append((node["root"], tuple(node["path"])))
            self.outputs.append((node["logits"], node["value"], node["reward"]))
        self.ids = {path: i for i, path in enumerate(self.paths)}
        self.missing: list[str] = []

    def root(self, problem: dict) -> RootOutput:
        """Returns the roots: latent ids [B], prior logits [B, A] (unmasked) and values [B]."""
        roots = problem["roots"]
        return RootOutput(np.arange(self.batch, dtype=np.int64), np.asarray(roots["logits"], np.float32),
                          np.asarray(roots["value"], np.float32))

    def _child(self, node: int, action: int) -> int:
        b, path = self.paths[node]
        key = (b, path + (action,))
        if key not in self.ids:
            self.missing.append(f"root {b} path {list(key[1])}")
            self.ids[key] = len(self.paths)
            self.paths.append(key)
            self.outputs.append(([0.0] * self.width, 0.0, 0.0))
        return self.ids[key]

    def __call__(self, latent: np.ndarray, actions: np.ndarray) -> RecurrentOutput:
        children = [self._child(node, action) for node, action in zip(latent.tolist(), actions.tolist())]
        logits, values, rewards = zip(*(self.outputs[c] for c in children))
        return RecurrentOutput(np.asarray(children, np.int64), np.asarray(rewards, np.float32),
                               np.asarray(logits, np.float32), np.asarray(values, np.float32))


def search(problem: dict, implementation: str) -> tuple[SearchResult, TableModel]:
    """Runs zenzero's muzero_search on a fixture problem with its settings; returns the result and the model."""
    settings = problem["settings"]
    model = TableModel(problem)
    gumbel = settings["policy"] == "gumbel"
    params = SearchParams(num_simulations=settings["num_simulations"], discount=settings["discount"],
                          pb_c_init=settings["pb_c_init"], pb_c_base=settings["pb_c_base"], gumbel=gumbel,
                          max_considered=settings["max_num_considered_actions"],
                          maxvisit_init=settings["maxvisit_init"], value_scale=settings["value_scale"],
                          q_range_floor=settings["q_range_floor"])
    result = muzero_search(model.root(problem), np.asarray(problem["roots"]["legal"], bool), model, params,
                           gumbel=np.asarray(problem["gumbel"], np.float32) if gumbel else None,
                           to_play=np.zeros(model.batch, np.int8) if settings["two_player"] else None,
                           implementation=implementation)
    return result, model


def zenzero_root_values(problem: dict) -> np.ndarray:
    """Returns mctx's root values without the root's own evaluation: the mean of the k backed-up returns."""
    k = problem["settings"]["num_simulations"]
    mctx_values = np.asarray(problem["mctx"]["root_value"])
    return ((k + 1) * mctx_values - np.asarray(problem["roots"]["value"], np.float32)) / k


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_search_matches_mctx(name, implementation):
    """The same visit counts (so the same tree), Q, root values, policy and action as mctx."""
    problem = PROBLEMS[name]
    golden = problem["mctx"]
    result, model = search(problem, implementation)
    visits = np.asarray(golden["visit_counts"])
    strays = (f"; zenzero expanded {len(model.missing)} nodes that mctx did not, first {model.missing[0]}"
              if model.missing else "")
    np.testing.assert_array_equal(result.visit_counts, visits, err_msg=f"{name}: root visit counts{strays}")
    assert not model.missing, f"{name}: the same root visits, another tree{strays}"
    visited = visits > 0
    np.testing.assert_allclose(result.q_values[visited], np.asarray(golden["q_values"])[visited], rtol=0,
                               atol=TOLERANCE, err_msg=f"{name}: Q of the visited root actions")
    np.testing.assert_allclose(result.root_values, zenzero_root_values(problem), rtol=0, atol=TOLERANCE,
                               err_msg=f"{name}: root values")
    # Gumbel: the improved policy softmax(logits + sigma(completed Q)); pUCT: the visit shares
    np.testing.assert_allclose(result.policy, golden["action_weights"], rtol=0, atol=TOLERANCE,
                               err_msg=f"{name}: policy")
    action = np.asarray(golden["action"])
    if problem["settings"]["policy"] == "gumbel":
        np.testing.assert_array_equal(result.action, action, err_msg=f"{name}: Gumbel's chosen action")
    else:
        unique = (visits == visits.max(axis=1, keepdims=True)).sum(axis=1) == 1
        np.testing.assert_array_equal(result.action[unique], action[unique], err_msg=f"{name}: most visited")


def test_the_fixture_covers_what_it_should():
    """Both policies, one and two players, illegal root actions, Gumbel noise both sampled and off, and a
    root whose first legal slot is not its likeliest (where the old first-simulation bug of pUCT shows)."""
    settings = [p["settings"] for p in PROBLEMS.values()]
    assert {s["policy"] for s in settings} == {"muzero", "gumbel"}
    assert {s["two_player"] for s in settings} == {False, True}
    assert {s["gumbel_scale"] for s in settings if s["policy"] == "gumbel"} == {0.0, 1.0}
    assert any(not all(row) for p in PROBLEMS.values() for row in p["roots"]["legal"])
    first_not_likeliest = [
        int(np.argmax(legal)) != int(np.argmax(np.where(legal, logits, -np.inf)))
        for p in PROBLEMS.values() if p["settings"]["policy"] == "muzero"
        for logits, legal in zip(p["roots"]["logits"], np.asarray(p["roots"]["legal"], bool))]
    assert any(first_not_likeliest)
    assert set(GOLDEN["recorded_with"]) >= {"mctx", "jax", "jaxlib"}
