"""Records golden search results from mctx, an implementation independent of zenzero's, into
tests/fixtures/mctx_golden.json, which tests/test_search_golden.py replays through zenzero's C++ core and
its Python reference. The equivalence test of those two cannot catch a bug that both share; this one can.

mctx and jax are not zenzero dependencies, and this script does not import zenzero: run it in a venv of
its own, from the repository root:

    python3 -m venv /tmp/mctx-venv && /tmp/mctx-venv/bin/pip install mctx==0.0.71 jax==0.10.2
    /tmp/mctx-venv/bin/python bench/golden/record_mctx.py [--out tests/fixtures/mctx_golden.json]

The committed fixture was recorded with mctx 0.0.71, jax and jaxlib 0.10.2, numpy 2.4.6, on CPU, in float64
(`jax_enable_x64`); the fixture stores the versions it was recorded with.

The problems. A few roots with a handful of actions, some of them illegal, and a deterministic model drawn
from jax's random keys: each node's key is its parent's folded with the action (the root's: the problem's
seed folded with the root's row), and the node's prior logits, value and reward are drawn from that key. The
fixture holds every node that mctx expanded, by its path of actions, with what the model gave there, so the
test can evaluate exactly the same model without jax (zenzero must expand the same nodes, or it fails to
find one). Every number the model gives is float32-representable, since zenzero takes float32.

Where zenzero's rules and mctx's defaults differ, the problems are set up so that the rules agree:
- pUCT (`muzero_policy`, `dirichlet_fraction=0`): mctx's `qtransform_by_parent_and_siblings` is replaced by
  `zenzero_puct_qtransform` below: Q min-max normalised over the whole tree (the MuZero pseudocode's
  MinMaxStats, dividing by at least `q_range_floor`, raw Q while the tree holds a single value), and an
  unvisited child valued at its parent's value (mctx's default: the lowest value, normalised to 0).
- zenzero's root, as in the MuZero pseudocode, does not count its own evaluation: after k simulations its
  visit count is k (at least 1 in pUCT's sqrt(N)) and its value the mean of the k backed-up returns; mctx's
  root counts its evaluation as one visit (k + 1, and the mean of k + 1 values); interior nodes agree. The
  qtransform counts the root's evaluation out of the value of its unvisited children, and scales the root's
  value term by f(k + 1) / f(max(k, 1)), with f(N) = (c1 + log((N + c2 + 1) / c2)) sqrt(N), which makes
  mctx's argmax the one with zenzero's N; the test converts the recorded root values.
- zenzero's min-max bounds are running bounds, widened at every backup and never narrowed; a qtransform only
  sees the current tree. They agree on the two pUCT families here: `consistent`, where every node below a
  root child has a value equal to the return of any of its actions (reward + discount * child value, on a
  grid of 2^-12 where float arithmetic is exact), so no edge's Q changes once it exists; and `bounded`,
  where every return lies in [0, 1] (one player) or [-1, 1] (two players) and `q_range_floor` exceeds the
  width, so both normalise by the floor and differ by an offset that no argmax sees. (Checked when this was
  written: on models of neither kind, with no floor, zenzero's trees left mctx's within 30 simulations in 6
  seeds of 6, and the reference with the current tree's bounds in place of its running ones followed mctx's.)
- Gumbel (`gumbel_muzero_policy`, its default `qtransform_completed_by_mix_value`, which is zenzero's rule):
  mctx rescales the completed Q of the root over all actions, the illegal ones (imputed with the mixed value)
  included; zenzero over the legal ones. They agree while some legal root action stays unvisited, so a root
  with an illegal action has more legal actions than `max_num_considered_actions` (or simulations). (Checked:
  a root with one illegal action, both legal ones visited and a value above their Q gives an improved policy
  of 0.018 for the worse action in mctx, 0.003 in zenzero.) The Gumbel noise that mctx drew is read from its
  tree (`extra_data.root_gumbel`) and recorded; zenzero's `gumbel=` takes it rounded to float32.
- Ties: mctx adds 1e-7 uniform noise to pUCT's scores; zenzero takes the first best slot. Each pUCT problem
  is recorded under several rng keys and must give the same tree under each.
- Two players: mctx's discount is -discount (the sign flip); zenzero gets `to_play` 0 at every root.
"""

from __future__ import annotations

import argparse
import functools
import json
import platform
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

try:  # not zenzero's dependencies: --help works without them, a recording needs them (see above)
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import jaxlib
    import mctx
except ImportError as exc:
    MISSING: ImportError | None = exc
else:
    MISSING = None

FIXTURE = Path(__file__).resolve().parents[2] / "tests" / "fixtures" / "mctx_golden.json"
GRID = 1024.0  # the consistent family's values and root rewards are multiples of 1 / GRID
TIE_KEYS = 3   # rng keys each pUCT problem is recorded under (their tie-breaking noise differs)


@dataclass(frozen=True)
class Problem:
    """One batch of roots searched once; the settings apply to both mctx and zenzero."""

    name: str
    policy: str                    # "muzero" (pUCT) or "gumbel"
    model: str                     # "consistent", "bounded" (pUCT) or "general" (Gumbel)
    seed: int                      # the model's and the search's
    num_actions: int
    illegal: tuple                 # per root: its illegal actions
    num_simulations: int
    discount: float                # zenzero's; mctx gets -discount with two players
    two_player: bool = False
    logit_scale: float = 1.0
    q_range_floor: float = 0.0     # pUCT
    max_num_considered_actions: int = 16  # Gumbel
    gumbel_scale: float = 1.0      # Gumbel
    pb_c_init: float = 1.25
    pb_c_base: float = 19652.0
    value_scale: float = 0.1       # Gumbel's qtransform_completed_by_mix_value defaults
    maxvisit_init: float = 50.0


PROBLEMS = (
    Problem("puct_consistent", "muzero", "consistent", seed=11, num_actions=5,
            illegal=((), (0,), (1, 3), (0, 4)), num_simulations=20, discount=0.75, logit_scale=1.5),
    Problem("puct_consistent_two_player", "muzero", "consistent", seed=12, num_actions=4,
            illegal=((), (2,), (0,)), num_simulations=16, discount=0.75, two_player=True),
    Problem("puct_bounded", "muzero", "bounded", seed=13, num_actions=4,
            illegal=((), (0,), (3,), (0, 1)), num_simulations=24, discount=0.8, q_range_floor=1.25),
    Problem("puct_few_simulations", "muzero", "bounded", seed=15, num_actions=5,
            illegal=((), (0,), (0, 1), (2,)), num_simulations=3, discount=0.8, q_range_floor=1.25, logit_scale=2.0),
    Problem("puct_bounded_two_player", "muzero", "bounded", seed=14, num_actions=5,
            illegal=((), (1,), (0, 2)), num_simulations=16, discount=0.9, two_player=True, q_range_floor=2.5),
    Problem("gumbel_sampled_noise", "gumbel", "general", seed=21, num_actions=6,
            illegal=((), (0,), (2,), ()), num_simulations=16, discount=0.9, max_num_considered_actions=4),
    Problem("gumbel_no_noise_two_player", "gumbel", "general", seed=22, num_actions=5,
            illegal=((), (), ()), num_simulations=12, discount=0.95, two_player=True, gumbel_scale=0.0),
    Problem("gumbel_two_considered", "gumbel", "general", seed=23, num_actions=4,
            illegal=((), (3,), ()), num_simulations=9, discount=0.97, max_num_considered_actions=2,
            logit_scale=2.0),
)


def check_rules_agree(problem: Problem) -> None:
    """Raises ValueError if the problem is outside the cases where zenzero's rules and mctx's agree."""
    if problem.model == "consistent" and (problem.discount != 0.75 or problem.q_range_floor != 0.0):
        raise ValueError(f"{problem.name}: the consistent model's grid is exact with discount 0.75 (and no floor)")
    if problem.model == "bounded" and problem.q_range_floor <= (2.0 if problem.two_player else 1.0):
        raise ValueError(f"{problem.name}: q_range_floor must exceed the width of the returns, 1 (2 with two players)")
    if problem.policy == "gumbel":
        for b, illegal in enumerate(problem.illegal):
            legal = problem.num_actions - len(illegal)
            if illegal and legal <= min(problem.max_num_considered_actions, problem.num_simulations):
                raise ValueError(f"{problem.name}: root {b} has an illegal action, and its legal ones may all be "
                                 "visited (mctx would rescale completed Q over the illegal ones as well)")
    elif problem.model == "general":
        raise ValueError(f"{problem.name}: pUCT takes a consistent or bounded model (running min-max bounds)")


def _draw(problem: Problem, key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Returns a node's prior logits [A], value and reward (the free reward of its incoming edge), float32."""
    k_logits, k_value, k_reward = jax.random.split(key, 3)
    logits = problem.logit_scale * jax.random.normal(k_logits, (problem.num_actions,), jnp.float32)
    u_value = jax.random.uniform(k_value, (), jnp.float32)
    u_reward = jax.random.uniform(k_reward, (), jnp.float32)
    if problem.model == "consistent":
        value = jnp.round((2 * u_value - 1) * GRID) / GRID
        reward = jnp.round((u_reward - 0.5) * GRID) / GRID
    elif problem.model == "bounded":
        # every return in [0, 1] (one player: v in [0, 1], r in [0, 1 - discount]) or in [-1, 1] (two players)
        span = 1.0 - problem.discount
        value = 2 * u_value - 1 if problem.two_player else u_value
        reward = span * (2 * u_reward - 1) if problem.two_player else span * u_reward
    else:
        value = 2 * u_value - 1
        reward = 0.6 * u_reward - 0.3
    return logits, value.astype(jnp.float32), reward.astype(jnp.float32)


def _mctx_discount(problem: Problem) -> float:
    """Returns the discount mctx applies to the child's value: negative with two players (the sign flip)."""
    return -problem.discount if problem.two_player else problem.discount


def make_root(problem: Problem) -> tuple[mctx.RootFnOutput, jax.Array]:
    """Returns the roots (prior logits [B, A], values [B], embeddings) and mctx's invalid-action mask [B, A]."""
    batch = len(problem.illegal)
    keys = jax.vmap(lambda b: jax.random.fold_in(jax.random.PRNGKey(problem.seed), b))(jnp.arange(batch))
    logits, values, _ = jax.vmap(functools.partial(_draw, problem))(keys)
    invalid = np.zeros((batch, problem.num_actions), bool)
    for b, actions in enumerate(problem.illegal):
        invalid[b, list(actions)] = True
    embedding = {"key": keys, "value": values, "depth": jnp.zeros(batch, jnp.int32)}
    root = mctx.RootFnOutput(prior_logits=logits.astype(jnp.float64), value=values.astype(jnp.float64),
                             embedding=embedding)
    return root, jnp.asarray(invalid)


def make_recurrent_fn(problem: Problem):
    """Returns mctx's recurrent_fn for the problem's model: the child's key is the parent's folded with the
    action; in the consistent family, a reward below a root child makes its parent's value the return."""
    discount = _mctx_discount(problem)

    def recurrent_fn(params, rng_key, action, embedding):
        del params, rng_key
        keys = jax.vmap(jax.random.fold_in)(embedding["key"], action)
        logits, values, rewards = jax.vmap(functools.partial(_draw, problem))(keys)
        if problem.model == "consistent":
            # exact on the grid (the consistent problems' discount is 3/4): v_parent = r + discount * v_child,
            # all multiples of 2^-12 below 2 (13 bits of float32's mantissa)
            below_root_child = embedding["depth"] >= 1
            rewards = jnp.where(below_root_child, embedding["value"] - np.float32(discount) * values, rewards)
        output = mctx.RecurrentFnOutput(reward=rewards.astype(jnp.float64),
                                        discount=jnp.full(action.shape, discount, jnp.float64),
                                        prior_logits=logits.astype(jnp.float64), value=values.astype(jnp.float64))
        return output, {"key": keys, "value": values, "depth": embedding["depth"] + 1}

    return recurrent_fn


def _exploration(n, pb_c_init: float, pb_c_base: float):
    """pUCT's (c1 + log((N + c2 + 1) / c2)) * sqrt(N), the factor of every child's prior term."""
    n = n.astype(jnp.float64)
    return (pb_c_init + jnp.log((n + pb_c_base + 1.0) / pb_c_base)) * jnp.sqrt(n)


def zenzero_puct_qtransform(tree: mctx.Tree, node_index, *, q_range_floor: float, pb_c_init: float,
                            pb_c_base: float):
    """mctx qtransform for zenzero's pUCT value term (tree: unbatched). Returns [A]: each child's Q, or for an
    unvisited child its parent's value, min-max normalised over every visited edge of the tree (dividing by at
    least q_range_floor; raw while the tree's Q values are all one); at the root, scaled so that mctx's
    prior term with N = k + 1 ranks the children as zenzero's with N = max(k, 1) (see the module docstring)."""
    edge_visited = tree.children_visits > 0  # [N, A]: every edge of the tree
    edge_q = tree.children_rewards + tree.children_discounts * tree.children_values
    low = jnp.min(jnp.where(edge_visited, edge_q, jnp.inf))
    high = jnp.max(jnp.where(edge_visited, edge_q, -jnp.inf))

    visits = tree.node_visits[node_index]
    at_root = node_index == tree.ROOT_INDEX
    # zenzero's root: the mean of the backed-up returns, without the root's own evaluation
    root_mean = (tree.node_values[node_index] * visits - tree.raw_values[node_index]) / jnp.maximum(visits - 1, 1)
    parent_value = jnp.where(at_root & (visits > 1), root_mean, tree.node_values[node_index])
    q = jnp.where(tree.children_visits[node_index] > 0, tree.qvalues(node_index), parent_value)
    normalised = jnp.where(high > low, (q - low) / jnp.maximum(high - low, q_range_floor), q)

    zenzero_n = jnp.maximum(visits - 1, 1)
    root_scale = _exploration(visits, pb_c_init, pb_c_base) / _exploration(zenzero_n, pb_c_init, pb_c_base)
    return normalised * jnp.where(at_root, root_scale, 1.0)


def compile_policy(problem: Problem):
    """Returns mctx's muzero_policy or gumbel_muzero_policy on the problem, jitted, as a function of the rng
    key (mctx consumes the key: tie-breaking noise for pUCT, the Gumbel noise for Gumbel)."""
    root, invalid = make_root(problem)
    recurrent_fn = make_recurrent_fn(problem)
    if problem.policy == "muzero":
        qtransform = functools.partial(zenzero_puct_qtransform, q_range_floor=problem.q_range_floor,
                                       pb_c_init=problem.pb_c_init, pb_c_base=problem.pb_c_base)
        search = functools.partial(mctx.muzero_policy, qtransform=qtransform, dirichlet_fraction=0.0,
                                   pb_c_init=problem.pb_c_init, pb_c_base=problem.pb_c_base, temperature=0.0)
    else:
        qtransform = functools.partial(mctx.qtransform_completed_by_mix_value, value_scale=problem.value_scale,
                                       maxvisit_init=problem.maxvisit_init)
        search = functools.partial(mctx.gumbel_muzero_policy, qtransform=qtransform,
                                   max_num_considered_actions=problem.max_num_considered_actions,
                                   gumbel_scale=problem.gumbel_scale)
    run = jax.jit(lambda key: search(None, key, root, recurrent_fn, problem.num_simulations,
                                     invalid_actions=invalid))
    return lambda seed: jax.device_get(run(jax.random.PRNGKey(seed)))


def _f32(x) -> float:
    """A float32 as the shortest decimal that reads back to it (short JSON, exact after a float32 cast)."""
    return float(np.format_float_positional(np.float32(x), unique=True, trim="-"))


def model_table(problem: Problem, tree: mctx.Tree) -> list[dict]:
    """Returns every node that mctx expanded below the roots: its root row, path of actions, and the model's
    prior logits [A], value and reward there."""
    nodes = []
    for b in range(tree.node_visits.shape[0]):
        paths = {0: []}
        for node in range(1, tree.node_visits.shape[1]):
            if tree.node_visits[b, node] == 0:
                continue
            parent, action = int(tree.parents[b, node]), int(tree.action_from_parent[b, node])
            paths[node] = paths[parent] + [action]
            nodes.append({"root": b, "path": paths[node],
                          "logits": [_f32(x) for x in tree.children_prior_logits[b, node]],
                          "value": _f32(tree.raw_values[b, node]),
                          "reward": _f32(tree.children_rewards[b, parent, action])})
    return nodes


def record(problem: Problem) -> dict:
    """Runs mctx on one problem and returns its fixture entry: settings, inputs, model table, mctx's outputs."""
    check_rules_agree(problem)
    policy = compile_policy(problem)
    out = policy(problem.seed)
    tree = out.search_tree
    if problem.policy == "muzero":
        for other in range(1, TIE_KEYS):
            again = policy(problem.seed + 1000 * other).search_tree
            if not (np.array_equal(again.children_visits, tree.children_visits)
                    and np.array_equal(again.children_index, tree.children_index)):
                raise RuntimeError(f"{problem.name}: mctx's tie-breaking noise changes the tree; choose another seed")
    summary = tree.summary()
    root, invalid = make_root(problem)
    settings = {k: v for k, v in asdict(problem).items() if k != "name"} | {"mctx_discount": _mctx_discount(problem)}
    entry = {"name": problem.name, "settings": settings,
             "roots": {"logits": [[_f32(x) for x in row] for row in np.asarray(root.prior_logits)],
                       "value": [_f32(x) for x in np.asarray(root.value)],
                       "legal": (~np.asarray(invalid)).tolist()},
             "model": model_table(problem, tree)}
    if problem.policy == "gumbel":
        entry["gumbel"] = np.asarray(tree.extra_data.root_gumbel).tolist()
    entry["mctx"] = {"visit_counts": np.asarray(summary.visit_counts).astype(int).tolist(),
                     "action": np.asarray(out.action).tolist(),
                     "action_weights": np.asarray(out.action_weights).tolist(),
                     "root_value": np.asarray(summary.value).tolist(),
                     "q_values": np.asarray(summary.qvalues).tolist()}
    return entry


def _dump(value, indent: int = 0) -> str:
    """JSON with one line per list of numbers and per model node: small, and diffs line by line."""
    pad, inner = " " * indent, " " * (indent + 1)
    flat = json.dumps(value)
    if not isinstance(value, (dict, list)) or len(flat) <= 100 or (
            isinstance(value, list) and not any(isinstance(v, (dict, list)) for v in value)):
        return flat
    if isinstance(value, dict):
        if "path" in value:  # a model node
            return flat
        items = [f"{inner}{json.dumps(k)}: {_dump(v, indent + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    return "[\n" + ",\n".join(inner + _dump(v, indent + 1) for v in value) + "\n" + pad + "]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=FIXTURE, help="the fixture to write")
    args = parser.parse_args()
    if MISSING is not None:
        raise SystemExit(f"record_mctx.py needs mctx and jax ({MISSING}); its docstring says how to install them")
    fixture = {
        "about": "Golden search results from mctx for tests/test_search_golden.py, written by "
                 "bench/golden/record_mctx.py (its docstring says how the problems match zenzero's rules).",
        "recorded_with": {"mctx": mctx.__version__, "jax": jax.__version__, "jaxlib": jaxlib.__version__,
                          "numpy": np.__version__, "python": platform.python_version(),
                          "backend": jax.default_backend(), "float64": True},
        "notes": [
            "roots.logits are the prior logits before masking (illegal entries included); model nodes are the "
            "nodes mctx expanded, by root row and path of actions, with the model's output there; every model "
            "number is a float32.",
            "mctx.root_value counts the root's own evaluation (node_values of the root, k + 1 values after k "
            "simulations); zenzero's root value does not: ((k + 1) * root_value - roots.value) / k.",
            "pUCT: mctx ran muzero_policy with zenzero_puct_qtransform (tree-wide min-max, unvisited children "
            "valued at their parent's value, the root's visit count as zenzero's), dirichlet_fraction 0 and "
            "temperature 0; its action is then a most visited one (ties drawn at random).",
            "pUCT models: 'consistent' (no edge's Q changes once expanded) or 'bounded' (q_range_floor above "
            "the width of every return), where zenzero's running min-max and a qtransform's agree.",
            "Gumbel: gumbel_muzero_policy with its default qtransform; gumbel is the noise mctx drew (float64; "
            "zenzero takes it as float32); a root with an illegal action keeps a legal one unvisited (mctx "
            "rescales completed Q over illegal ones too).",
            "Two players: mctx's discount is -discount; zenzero's to_play is 0 at every root.",
        ],
        "problems": [record(p) for p in PROBLEMS],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(_dump(fixture) + "\n")
    print(f"wrote {args.out}: {len(PROBLEMS)} problems")


if __name__ == "__main__":
    main()
