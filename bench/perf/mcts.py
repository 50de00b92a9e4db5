"""Simulations per second of the search, with a fake model (random numpy outputs, no network) and all the
Python glue of the search loop, for B in {1, 8, 64, 256} and A in {2, 9, 18}, 50 simulations.

    python bench/perf/mcts.py [--lightzero PATH_TO_mz_tree.so] [--seconds S]

The model's outputs are random arrays drawn before timing and cycled. If LightZero's compiled MuZero tree
(`lzero.mcts.ctree.ctree_muzero.mz_tree`) can be imported, or its .so is given with --lightzero, its
search loop (as LightZero's MuZeroMCTSCtree.search drives it, less torch) runs on the same workload in
the same run and the ratio is printed. Also prints the speed-up of two threads searching two batches at
once over one thread (the core releases the GIL).
"""

from __future__ import annotations

import argparse
import importlib.machinery
import importlib.util
import threading
import time

import numpy as np

from zenzero.models.protocol import RecurrentOutput, RootOutput
from zenzero.search import SearchParams, muzero_search

SIMULATIONS = 50
LATENT = 64


_POOLS: dict = {}


def fake_model(rng: np.random.Generator, num_actions: int):
    """A recurrent function returning random outputs, drawn before timing and cycled, so that the figures
    are of the search and its glue, not of the random number generator."""
    counter = [0]

    def recurrent(latent, actions):
        n = len(actions)
        key = (n, num_actions)
        if key not in _POOLS:
            _POOLS[key] = [RecurrentOutput(rng.standard_normal((n, LATENT), np.float32),
                                           rng.standard_normal(n, np.float32),
                                           rng.standard_normal((n, num_actions), np.float32),
                                           rng.standard_normal(n, np.float32))
                           for _ in range(64)]
        counter[0] += 1
        return _POOLS[key][counter[0] % 64]
    return recurrent


def zenzero_search(batch: int, num_actions: int, rng: np.random.Generator) -> None:
    params = SearchParams(num_simulations=SIMULATIONS)
    legal = np.ones((batch, num_actions), bool)
    noise = rng.dirichlet([0.3] * num_actions, size=batch)
    root = RootOutput(rng.standard_normal((batch, LATENT), np.float32),
                      rng.standard_normal((batch, num_actions), np.float32), rng.standard_normal(batch, np.float32))
    muzero_search(root, legal, fake_model(rng, num_actions), params, noise=noise)


def load_lightzero(path: str | None):
    if path:
        loader = importlib.machinery.ExtensionFileLoader("mz_tree", path)
        spec = importlib.util.spec_from_file_location("mz_tree", path, loader=loader)
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
        return module
    try:
        from lzero.mcts.ctree.ctree_muzero import mz_tree  # type: ignore
        return mz_tree
    except Exception:
        return None


def lightzero_search(tree, batch: int, num_actions: int, rng: np.random.Generator) -> None:
    """LightZero's MuZeroMCTSCtree.search loop on the fake model (its glue: lists across the boundary)."""
    legal_actions = [list(range(num_actions)) for _ in range(batch)]
    roots = tree.Roots(batch, legal_actions)
    noises = [rng.dirichlet([0.3] * num_actions).astype(np.float32).tolist() for _ in range(batch)]
    to_play = [-1] * batch
    roots.prepare(0.25, noises, [0.0] * batch, rng.standard_normal((batch, num_actions)).tolist(), to_play)
    latent_path = [rng.standard_normal((batch, LATENT), np.float32)]
    stats = tree.MinMaxStatsList(batch)
    stats.set_delta(0.01)
    model = fake_model(rng, num_actions)
    for sim in range(SIMULATIONS):
        results = tree.ResultsWrapper(num=batch)
        ix_path, ix_batch, last_actions, virtual_to_play = tree.batch_traverse(roots, 19652, 1.25, 0.997, stats,
                                                                               results, to_play)
        latents = np.asarray([latent_path[ix][iy] for ix, iy in zip(ix_path, ix_batch)])
        next_latent, reward, logits, value = model(latents, np.asarray(last_actions))
        latent_path.append(next_latent)
        tree.batch_backpropagate(sim + 1, 0.997, reward.reshape(-1).tolist(), value.reshape(-1).tolist(),
                                 logits.tolist(), stats, results, virtual_to_play)
    roots.get_distributions()
    roots.get_values()


def rate(search, batch: int, num_actions: int, seconds: float) -> float:
    """Returns simulations per second of `search` run repeatedly for about `seconds`."""
    rng = np.random.default_rng(0)
    search(batch, num_actions, rng)  # warm-up
    done, start = 0, time.perf_counter()
    while True:
        search(batch, num_actions, rng)
        done += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and done >= 3:
            return done * batch * SIMULATIONS / elapsed


def two_threads(batch: int, num_actions: int, seconds: float) -> float:
    """Returns total simulations per second of two threads searching two batches at once."""
    counts = [0, 0]
    stop = time.perf_counter() + seconds

    def work(i: int) -> None:
        rng = np.random.default_rng(i)
        while time.perf_counter() < stop:
            zenzero_search(batch, num_actions, rng)
            counts[i] += 1

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    start = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return sum(counts) * batch * SIMULATIONS / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lightzero", default=None, help="path to LightZero's mz_tree .so")
    parser.add_argument("--seconds", type=float, default=1.5)
    args = parser.parse_args()
    lz = load_lightzero(args.lightzero)
    print(f"{SIMULATIONS} simulations, fake model, latent {LATENT}; "
          f"LightZero ctree: {'yes' if lz else 'not importable'}")
    print(f"{'B':>4} {'A':>3} {'zenzero sims/s':>15} {'LightZero sims/s':>17} {'ratio':>6}")
    for batch in (1, 8, 64, 256):
        for num_actions in (2, 9, 18):
            ours = rate(zenzero_search, batch, num_actions, args.seconds)
            if lz is not None:
                theirs = rate(lambda b, a, r: lightzero_search(lz, b, a, r), batch, num_actions, args.seconds)
                print(f"{batch:>4} {num_actions:>3} {ours:>15,.0f} {theirs:>17,.0f} {ours / theirs:>6.2f}")
            else:
                print(f"{batch:>4} {num_actions:>3} {ours:>15,.0f} {'-':>17} {'-':>6}")
    one = rate(zenzero_search, 256, 18, args.seconds * 2)
    both = two_threads(256, 18, args.seconds * 2)
    print(f"\ntwo threads, B=256 A=18: {both:,.0f} sims/s vs one thread {one:,.0f}: {both / one:.2f}x")


if __name__ == "__main__":
    main()
