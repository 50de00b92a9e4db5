"""What 2048 scores mean, and what a run's collectors played: the yardsticks O8's runs are read against.

    python bench/game2048_probe.py baselines [--games 200]
    python bench/game2048_probe.py moves RUN_DIR [RUN_DIR ...]
    python bench/game2048_probe.py retrain RUN_DIR CONFIG STEPS OUT_DIR [--set KEY=VALUE ...]

`baselines` plays the policies that need no learning, on the same seeds: a uniformly random legal move, the
legal move of largest immediate reward (ties broken at random), and every fixed order of preference over the
four moves (the first legal move of the order). Orders that try two opposite moves first (up then down, left
then right) pile tiles back and forth; orders that try two adjacent moves first keep the big tiles in a
corner, the first thing a person learns about 2048. A learner whose evaluation (the most visited move, no
noise) lands near either group may have learned little more than such an order.

`moves` reads the replay a run's arranger saved (RUN_DIR/arranger/snapshot.npz) and prints, over the latest
third of its segments, how often each move was played and how often the next move repeats, reverses or turns
from the one before.

`retrain` trains a fresh network of CONFIG (with overrides) for STEPS learner steps on RUN_DIR's saved
replay, sampled uniformly, printing the loss terms ten times, and writes OUT_DIR/weights_final.pt for
`zenzero eval OUT_DIR/weights_final.pt --config CONFIG`: two systems trained on the same data, so that what
differs is what each makes of it (and how its search plays), not what its own collectors gathered.
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import numpy as np

ACTION_NAMES = ("up", "right", "down", "left")


def play(choose, seed: int) -> float:
    """Plays one game of 2048 (num_chances 2) with choose(env, timestep) -> move; returns the score."""
    from zenzero.envs.game2048 import Game2048

    env = Game2048()
    step = env.reset(seed=seed)
    score = 0.0
    while not step.terminated:
        step = env.step(choose(env, step))
        score += step.reward
    return score


def baselines(games: int) -> None:
    from zenzero.envs.game2048 import slide

    rng = np.random.default_rng(0)
    seeds = range(10_000, 10_000 + games)

    last, reversals = [-1], [0, 0]  # the last move; (reversals, moves after a first)

    def random_move(env, step):
        move = int(rng.choice(np.flatnonzero(step.legal)))
        if last[0] >= 0 and env.moves > 0:
            reversals[0] += (move - last[0]) % 4 == 2
            reversals[1] += 1
        last[0] = move
        return move

    def greedy(env, step):
        _, rewards, _ = slide(np.repeat(env.board[None], 4, 0), np.arange(4))
        scores = np.where(step.legal, rewards + rng.random(4) * 0.5, -np.inf)  # ties at random
        return int(np.argmax(scores))

    def report(name, scores):
        print(f"{name:<42} mean {np.mean(scores):8.1f}  std {np.std(scores):7.1f}  ({len(scores)} games)", flush=True)

    report("uniformly random legal move", [play(random_move, s) for s in seeds])
    print(f"  (its next move reverses the last {reversals[0] / max(reversals[1], 1):.2f} of the time)")
    report("largest immediate reward (random ties)", [play(greedy, s) for s in seeds])
    groups = {"opposite": [], "adjacent": []}
    for order in itertools.permutations(range(4)):
        scores = [play(lambda env, step, o=order: next(a for a in o if step.legal[a]), s) for s in seeds]
        group = "opposite" if (order[1] - order[0]) % 4 == 2 else "adjacent"
        groups[group].append(np.mean(scores))
        report("fixed order " + " > ".join(ACTION_NAMES[a] for a in order), scores)
    for group, means in groups.items():
        print(f"{len(means)} orders with two {group} moves first: means {min(means):.0f} to {max(means):.0f}")


def moves(run_dirs: list[str]) -> None:
    from zenzero.replay.store import read_snapshot

    for run in run_dirs:
        snapshot = read_snapshot(Path(run) / "arranger" / "snapshot.npz")
        actions = snapshot["actions"].astype(np.int64)
        segments = snapshot["segments"]
        counts = np.zeros(4)
        turns = np.zeros(3)  # same, opposite, adjacent
        for first, _, positions in segments[len(segments) * 2 // 3:]:
            played = actions[first:first + positions]
            counts += np.bincount(played, minlength=4)
            delta = (played[1:] - played[:-1]) % 4
            turns += [(delta == 0).sum(), (delta == 2).sum(), ((delta == 1) | (delta == 3)).sum()]
        shares = counts / max(counts.sum(), 1)
        turns /= max(turns.sum(), 1)
        print(f"{run}: moves " + " ".join(f"{n} {s:.2f}" for n, s in zip(ACTION_NAMES, shares))
              + f"; the next move repeats {turns[0]:.2f}, reverses {turns[1]:.2f}, turns {turns[2]:.2f}")


def retrain(run_dir: str, config_path: str, steps: int, out_dir: str, overrides: list[str]) -> None:
    import torch

    from zenzero.bus.messages import DataSpec
    from zenzero.config import load_config
    from zenzero.envs.factory import env_spec
    from zenzero.learning.trainer import Trainer
    from zenzero.models.registry import configure_torch
    from zenzero.replay.replay import Replay
    from zenzero.replay.store import read_snapshot

    configure_torch()
    config = load_config(config_path, overrides)
    spec = DataSpec.of(env_spec(config.env), config)
    replay = Replay.of_config(spec, config, np.random.default_rng(0), prioritized=False)
    replay.load_snapshot(read_snapshot(Path(run_dir) / "arranger" / "snapshot.npz"))
    torch.manual_seed(0)
    trainer = Trainer(spec, config)
    print(f"{config_path} {overrides}: {replay.num_positions:,} positions of {run_dir}", flush=True)
    start, sums, every = time.monotonic(), {}, max(1, steps // 10)
    for step in range(1, steps + 1):
        batch = replay.sample(config.learner.batch_size, step, "retrain", beta=0.4, extras=trainer.extras)
        losses, _ = trainer.train_step(batch)
        for name, value in losses.items():
            if name.endswith("loss"):
                sums[name] = sums.get(name, 0.0) + value
        if step % every == 0:
            print(f"step {step} ({time.monotonic() - start:.0f} s) "
                  + " ".join(f"{name} {value / every:.3f}" for name, value in sums.items()), flush=True)
            sums = {}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.save({"net": trainer.net.state_dict(), "version": 1, "step": steps}, out / "weights_final.pt")
    print(f"wrote {out / 'weights_final.pt'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("baselines").add_argument("--games", type=int, default=200)
    sub.add_parser("moves").add_argument("run_dirs", nargs="+")
    again = sub.add_parser("retrain")
    for name in ("run_dir", "config", "steps", "out_dir"):
        again.add_argument(name, type=int if name == "steps" else str)
    again.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    if args.command == "baselines":
        baselines(args.games)
    elif args.command == "moves":
        moves(args.run_dirs)
    else:
        retrain(args.run_dir, args.config, args.steps, args.out_dir, args.overrides)


if __name__ == "__main__":
    main()
