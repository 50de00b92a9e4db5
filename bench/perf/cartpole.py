"""Time to the CartPole goal: runs `zenzero launch` on the shipped config and prints env steps per second,
env steps and wall-clock seconds to the goal, side by side with LightZero's figures on this kind of machine.

    python bench/perf/cartpole.py [--runs N] [--set KEY=VALUE ...]

LightZero 0.2.0 is not run here (its install pulls in DI-engine and a torch of its own); its figures are
the reference measured on this kind of machine with its shipped CartPole MuZero config (8 envs,
25 simulations, batch 256, 100 updates per collect): first eval return of 200 (over 3 episodes) after
4,413 env steps and 542 s.

"env steps to goal" is the total when the evaluator reported the goal; "trained on" the total when the
learner published the weights that reached it (the evaluator runs behind the learner, so the first is
the wall-clock view and the second the sample-efficiency view; LightZero evaluates in line, where the
two are the same).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from zenzero.tools.run_log import EnvSteps, read_jsonl

ROOT = Path(__file__).resolve().parents[2]
LIGHTZERO = {"env_steps": 4413, "wall_s": 542.0}


def one_run(runs_dir: Path, overrides: list[str]) -> dict:
    cmd = [sys.executable, "-m", "zenzero.cli", "launch", str(ROOT / "configs" / "cartpole_muzero.yaml"),
           f"--set=run.runs_dir={runs_dir}", "--set=run.progress_interval_s=30", *[f"--set={o}" for o in overrides]]
    subprocess.run(cmd, check=False)
    run_dir = max(runs_dir.iterdir(), key=lambda p: p.stat().st_mtime)
    summary = json.loads((run_dir / "summary.json").read_text())
    records = read_jsonl(run_dir / "metrics.jsonl")
    collector = [r for r in records if r["service"] == "collector"]
    first, last = min(r["time"] for r in collector), max(r["time"] for r in collector)
    steps = EnvSteps()
    for r in collector:
        steps.update(r)
    summary["env_steps_per_s"] = steps.total / max(last - first, 1e-9)
    summary["run_dir"] = str(run_dir)
    return summary


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        results = [one_run(Path(tmp), args.overrides) for _ in range(args.runs)]
    print(f"\n{'run':>4} {'env steps/s':>12} {'env steps to goal':>18} {'trained on':>11} "
          f"{'wall s to goal':>15}  result")
    reached = []
    for i, r in enumerate(results):
        goal = r["goal_reached"]
        if goal:
            reached.append(goal)
            print(f"{i:>4} {r['env_steps_per_s']:>12.0f} {goal['env_steps']:>18,} {goal['weights_env_steps']:>11,} "
                  f"{goal['wall_s']:>15.0f}  eval return {goal['eval_return']:.1f}")
        else:
            print(f"{i:>4} {r['env_steps_per_s']:>12.0f} {'-':>18} {'-':>11} {'-':>15}  {r['reason']}")
    print(f"{'LZ':>4} {'':>12} {LIGHTZERO['env_steps']:>18,} {'':>11} {LIGHTZERO['wall_s']:>15.0f}  "
          "LightZero 0.2.0 (reference)")
    if reached:
        wall = statistics.median(g["wall_s"] for g in reached)
        steps = statistics.median(g["env_steps"] for g in reached)
        trained = statistics.median(g["weights_env_steps"] for g in reached)
        print(f"\nmedian over {len(reached)} of {len(results)} runs: wall-clock to goal {wall:.0f} s "
              f"({LIGHTZERO['wall_s'] / wall:.2f}x faster than LightZero), env steps to goal {steps:,.0f} "
              f"({steps / LIGHTZERO['env_steps']:.1f}x LightZero's); env steps when the goal's weights were "
              f"published {trained:,.0f} ({trained / LIGHTZERO['env_steps']:.1f}x)")
    return 0 if len(reached) == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
