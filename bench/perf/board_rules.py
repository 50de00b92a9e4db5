"""What share of a board-game collector's time goes to the rules (the paper notes that board-game AlphaZero
can spend more than half its time in the environment).

    python bench/perf/board_rules.py [--configs configs/tictactoe_alphazero.yaml ...] [--moves 20] [--envs 16]

For each config, the collector's loop alone (no bus): `--envs` games stepped together, each move one
batched search by the config's agent with a freshly initialised network, for `--moves` moves after two of
warm-up. Every call into the rules (OpenSpiel's state through `SpielGame`: clone, step, legal_mask,
is_terminal, terminal_value, to_play, observation) is timed; prints the rules' share of the loop's time, the
network's share (InferenceModel calls), and env steps/s. The timers themselves add about 1 us per call.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from zenzero.algorithms import make_agent
from zenzero.config import load_config
from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import env_spec
from zenzero.games.spiel import SpielGame
from zenzero.models.inference import InferenceModel
from zenzero.models.registry import configure_torch, make_inference_model

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ["tictactoe_alphazero.yaml", "connect_four_alphazero.yaml", "go9_alphazero.yaml"]
RULES = ("clone", "step", "legal_mask", "is_terminal", "terminal_value", "to_play", "observation")


class Timer:
    def __init__(self):
        self.seconds = 0.0

    def wrap(self, fn):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start
        return timed


def measure(config_path: Path, moves: int, envs: int) -> dict:
    configure_torch()
    config = load_config(config_path)
    spec = env_spec(config.env)
    agent = make_agent(make_inference_model(spec, config), config, spec.action, np.random.default_rng(0))
    batch = EnvBatch.make(config.env, envs, seed=0)

    def play(n: int) -> None:
        for _ in range(n):
            decision = agent.act(batch.observe(), temperature=1.0)
            batch.step(decision.actions)

    play(2)
    rules, network = Timer(), Timer()
    originals = {name: getattr(SpielGame, name) for name in RULES}
    initial = InferenceModel.initial
    try:
        for name, fn in originals.items():
            setattr(SpielGame, name, rules.wrap(fn))
        InferenceModel.initial = network.wrap(initial)
        start = time.perf_counter()
        play(moves)
        total = time.perf_counter() - start
    finally:
        for name, fn in originals.items():
            setattr(SpielGame, name, fn)
        InferenceModel.initial = initial
    return {"config": config_path.name, "simulations": config.algorithm.num_simulations, "total_s": total,
            "rules_share": rules.seconds / total, "network_share": network.seconds / total,
            "env_steps_per_s": moves * envs / total}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="*", type=Path, default=[ROOT / "configs" / c for c in CONFIGS])
    parser.add_argument("--moves", type=int, default=20)
    parser.add_argument("--envs", type=int, default=16)
    args = parser.parse_args()
    print(f"{'config':<32} {'sims':>5} {'rules':>7} {'network':>8} {'search and rest':>16} {'env steps/s':>12}")
    for path in args.configs:
        r = measure(path, args.moves, args.envs)
        rest = 1.0 - r["rules_share"] - r["network_share"]
        print(f"{r['config']:<32} {r['simulations']:>5} {r['rules_share']:>7.1%} {r['network_share']:>8.1%} "
              f"{rest:>16.1%} {r['env_steps_per_s']:>12.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
