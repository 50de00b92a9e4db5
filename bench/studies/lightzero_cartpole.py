"""LightZero's own shipped CartPole MuZero, one seed: run with the python of a venv where the PyPI package
`lightzero` is installed (bench/studies/e2e.py does). It imports nothing of zenzero.

    LIGHTZERO_VENV/bin/python bench/studies/lightzero_cartpole.py --seed 0 --exp DIR [--max-env-step 100000]

The config is `zoo.classic_control.cartpole.config.cartpole_muzero_config` as shipped (8 collector envs,
25 simulations, batch 256, 100 updates per collect of 8 episodes, 3 evaluation episodes, stop value 200),
with `cuda` off (this machine has no GPU) and `exp_name` set to DIR. LightZero stops when its evaluation
reaches the stop value. DIR.json holds the wall time at the start (and the end); LightZero's TensorBoard
events under DIR/log/serial hold each evaluation (`evaluator_step/reward_mean` at env steps, with wall
times).
"""

from __future__ import annotations

import argparse
import json
import os
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--exp", required=True, help="LightZero's exp_name: the folder it writes its logs to")
    parser.add_argument("--max-env-step", type=int, default=100_000)
    args = parser.parse_args()
    start = time.time()
    from lzero.entry import train_muzero
    from zoo.classic_control.cartpole.config.cartpole_muzero_config import create_config, main_config

    exp = os.path.abspath(args.exp)
    os.makedirs(os.path.dirname(exp), exist_ok=True)
    os.chdir(os.path.dirname(exp))  # LightZero writes to ./<exp_name>/ (a new name if that folder exists)
    main_config.policy.cuda = False
    main_config.exp_name = os.path.basename(exp)
    times = {"start": start, "seed": args.seed}
    with open(exp + ".json", "w") as f:
        json.dump(times, f)
    train_muzero([main_config, create_config], seed=args.seed, max_env_step=args.max_env_step)
    with open(exp + ".json", "w") as f:
        json.dump({**times, "end": time.time()}, f)


if __name__ == "__main__":
    main()
