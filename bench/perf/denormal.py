"""Learner speed with and without flushing denormal floats to zero, on a network trained for a while.

    python bench/perf/denormal.py [--checkpoint RUN_DIR/learner/checkpoint.pt] [--steps 1500]

With a learner checkpoint of a CartPole run (its config.yaml beside the learner folder) it times
`Trainer.train_step` of that trained network; without one, it first trains a fresh network for `--steps`
steps on batches of a replay of random CartPole-sized segments. Prints steps/s of a fresh and of the
trained network, each with denormals kept and flushed (`zenzero.models.registry.configure_torch`), and
the ratio.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from zenzero.algorithms import data_spec, make_trainer
from zenzero.config import load_config
from zenzero.learning.checkpoint import read_checkpoint
from zenzero.learning.trainer import Trainer
from zenzero.replay.replay import Replay
from zenzero.specs import EnvSpec
from zenzero.testing.fakes import segment

ROOT = Path(__file__).resolve().parents[2]


def steps_per_s(trainer: Trainer, batch, n: int = 30) -> float:
    trainer.train_step(batch)
    start = time.perf_counter()
    for _ in range(n):
        trainer.train_step(batch)
    return n / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=None)
    parser.add_argument("--steps", type=int, default=1500)
    args = parser.parse_args()
    torch.set_num_threads(1)
    default = ROOT / "configs" / "cartpole_muzero.yaml"
    config = load_config(args.checkpoint.parent.parent / "config.yaml" if args.checkpoint else default)
    spec = data_spec(EnvSpec.discrete((4,), 2), config)
    # the batches' shapes follow the config (a checkpoint's may unroll further)
    replay = Replay.of_config(spec, config, np.random.default_rng(0), prioritized=False, capacity=20_000)
    for seq in range(50):
        replay.insert(segment(spec, 200, seq=seq, rng=np.random.default_rng(seq)))
    batches = [replay.sample(256, i, "bench") for i in range(16)]
    torch.set_flush_denormal(False)
    trained = make_trainer(spec, config)
    if args.checkpoint:
        trained.load_state(read_checkpoint(args.checkpoint))
    else:
        for i in range(args.steps):
            trained.train_step(batches[i % len(batches)])
    state = trained.state()
    for flush in (False, True):
        torch.set_flush_denormal(flush)
        fresh, again = make_trainer(spec, config), make_trainer(spec, config)
        again.load_state(state)
        print(f"denormals {'flushed' if flush else 'kept   '}: fresh network {steps_per_s(fresh, batches[0]):6.1f} "
              f"steps/s, trained (step {again.step}) {steps_per_s(again, batches[0]):6.1f} steps/s")


if __name__ == "__main__":
    main()
