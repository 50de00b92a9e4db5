"""Stop a CartPole run part-way and resume it: does it go on where it stopped?

    python bench/robustness/resume.py [--band 50 195] [--runs 3] [--set KEY=VALUE ...]

Launches the shipped CartPole config and sends Ctrl-C (SIGINT) at the first evaluation whose mean return
falls in the band (mid-training: above the untrained agent, below the goal of 195), then runs
`zenzero launch --resume RUN_DIR` until the goal. A run whose returns jump over the band is stopped and
not counted. Prints, per run, the last eval return before the stop, the first one after the resume (the
checkpoint's weights), their difference (goal: within 10%), and whether and when the resumed run reached
the goal.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from zenzero.tools.run_log import read_jsonl

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "cartpole_muzero.yaml"


def eval_returns(run_dir: Path, skip: int = 0) -> list[float]:
    """Returns the evaluator's mean returns in metrics.jsonl, after the first `skip` records."""
    records = read_jsonl(run_dir / "metrics.jsonl")[skip:]
    return [r["eval_return_mean"] for r in records if r["service"] == "evaluator" and "eval_return_mean" in r]


def first_session(runs_dir: Path, band: tuple[float, float], overrides: list[str]) -> tuple[Path, float]:
    """Runs until an eval return >= band[0] and stops it with SIGINT; returns the run dir and the last eval
    return before the stop."""
    cmd = [sys.executable, "-m", "zenzero.cli", "launch", str(CONFIG), f"--set=run.runs_dir={runs_dir}",
           "--set=run.goal_return=1000", *[f"--set={o}" for o in overrides]]
    launcher = subprocess.Popen(cmd)
    while launcher.poll() is None:
        dirs = list(runs_dir.iterdir())
        if dirs and any(r >= band[0] for r in eval_returns(dirs[0])):
            launcher.send_signal(signal.SIGINT)
            break
        time.sleep(0.2)
    launcher.wait()
    (run_dir,) = runs_dir.iterdir()
    return run_dir, eval_returns(run_dir)[-1]


def resumed_session(run_dir: Path, overrides: list[str]) -> tuple[float, dict]:
    """Resumes until the goal; returns the first eval return after the resume and the summary."""
    skip = len(read_jsonl(run_dir / "metrics.jsonl"))
    cmd = [sys.executable, "-m", "zenzero.cli", "launch", "--resume", str(run_dir),
           *[f"--set={o}" for o in ["run.goal_return=195", *overrides]]]
    subprocess.run(cmd, check=False)
    after = eval_returns(run_dir, skip)
    return (after[0] if after else float("nan")), json.loads((run_dir / "summary.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--band", type=float, nargs=2, default=(50.0, 195.0), metavar=("LOW", "HIGH"),
                        help="stop at the first eval return in [LOW, HIGH)")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    args = parser.parse_args()
    rows, skipped = [], 0
    while len(rows) < args.runs and skipped < 2 * args.runs:
        with tempfile.TemporaryDirectory() as tmp:
            run_dir, before = first_session(Path(tmp), args.band, args.overrides)
            if before >= args.band[1]:
                skipped += 1
                print(f"eval return jumped to {before:.1f}, over the band: not counted", flush=True)
                continue
            after, summary = resumed_session(run_dir, args.overrides)
            rows.append((before, after, summary))
    print(f"\n{'before stop':>12} {'after resume':>13} {'difference':>11} {'goal':>5} {'resumed wall s':>15} "
          f"{'env steps':>10} {'learner step':>13}")
    for before, after, summary in rows:
        goal = summary.get("goal_reached")
        print(f"{before:>12.1f} {after:>13.1f} {abs(after - before) / before:>10.1%} {'yes' if goal else 'no':>5} "
              f"{summary['wall_s']:>15.0f} {summary['env_steps']:>10,} {summary['learner_step']:>13,}")
    print(f"runs whose returns jumped over the band (not counted): {skipped}")


if __name__ == "__main__":
    main()
