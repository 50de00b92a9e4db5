"""EfficientZero on LunarLander-v3 with and without reanalyze, at a fixed budget: issue 48's measurement.

    python bench/studies/reanalyze_lunarlander.py [--seeds 100 101] [--budget 100000] [--parallel 2] [--out DIR]
                                          [--json bench/studies/reanalyze_lunarlander.json]

Cells: `reanalyze` is configs/lunarlander_efficientzero.yaml as shipped (arranger.reanalyze_ratio 0.99, the
learner waiting for the reanalyzers); `no_reanalyze` the same with arranger.reanalyze_ratio 0. Each run is
`zenzero launch CONFIG --set run.seed=SEED --set run.max_env_steps=BUDGET --set run.goal_return=null` (a fixed
budget: no early stop at the goal), then its final weights (`weights_final.pt`) evaluated offline on 20 fresh
episodes by `zenzero.acting.evaluation.evaluate`, the evaluator's code, with the episode seeds of the
run's `offline_eval` stream (`zenzero.config.seeds`: no training or in-run evaluation episode shares them).
The default seeds, 100 and 101, were never used to tune a LunarLander config (those were 0 and 1).

Resumable at run granularity: a run whose directory has a summary and whose offline evaluation is in the JSON
is kept; an interrupted one is launched again. `--parallel 2` runs two at a time (compare them by env steps,
not wall time). The JSON holds every run: cell, seed, overrides, commit, the eval curve (env steps the
weights were trained on, mean return of the evaluator's rounds), the final evaluation's 20 returns, the
arranger's reanalyzed and served batch counts, env and learner steps and wall time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from e2e import commit, fresh_returns

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "lunarlander_efficientzero.yaml"
CELLS = {"reanalyze": [], "no_reanalyze": ["arranger.reanalyze_ratio=0"]}
EPISODES = 20


def launch(cell: str, seed: int, budget: int, out: Path, port: int) -> Path | None:
    """Launches one run (unless its directory already has a summary); returns its run directory."""
    runs_dir = out / cell / f"seed{seed}"
    done = [d for d in runs_dir.glob("*/summary.json")] if runs_dir.is_dir() else []
    if done:
        return max(done, key=lambda p: p.stat().st_mtime).parent
    overrides = [f"run.seed={seed}", f"run.max_env_steps={budget}", "run.goal_return=null", "run.max_wall_s=43200",
                 f"run.runs_dir={runs_dir}", f"run.name=ll-{cell}-{seed}", f"bus.router=tcp/127.0.0.1:{port}",
                 "run.progress_interval_s=60", *CELLS[cell]]
    runs_dir.mkdir(parents=True, exist_ok=True)
    log = open(runs_dir / "launch.log", "a")
    subprocess.run([sys.executable, "-m", "zenzero.cli", "launch", str(CONFIG), *[f"--set={o}" for o in overrides]],
                   stdout=log, stderr=subprocess.STDOUT, check=False)
    done = list(runs_dir.glob("*/summary.json"))
    return max(done, key=lambda p: p.stat().st_mtime).parent if done else None


def record(cell: str, seed: int, run_dir: Path) -> dict:
    """Returns the run's record: its curve, counts and final evaluation."""
    from zenzero.tools.plot import eval_curve
    from zenzero.tools.run_log import read_jsonl

    metrics = read_jsonl(run_dir / "metrics.jsonl")
    steps, returns = eval_curve(metrics)
    arranger = {}
    for m in metrics:
        if m.get("service") == "arranger":
            arranger = m
    summary = json.loads((run_dir / "summary.json").read_text())
    finals = fresh_returns(run_dir / "weights_final.pt", seed, EPISODES)
    return {"cell": cell, "seed": seed, "config": str(CONFIG.relative_to(ROOT)), "overrides": CELLS[cell],
            "commit": commit(), "run_dir": str(run_dir), "summary": summary,
            "curve": {"env_steps": [int(s) for s in steps], "eval_return": [float(r) for r in returns]},
            "reanalyzed_batches": arranger.get("reanalyzed_batches"), "batches_served": arranger.get("batches_served"),
            "final_eval": {"episodes": EPISODES, "weights": "weights_final.pt", "returns": finals,
                           "mean": float(np.mean(finals)), "std": float(np.std(finals, ddof=1))}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[100, 101])
    parser.add_argument("--budget", type=int, default=100_000)
    parser.add_argument("--parallel", type=int, default=2)
    parser.add_argument("--cells", nargs="+", default=list(CELLS), choices=list(CELLS))
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "reanalyze_lunarlander")
    parser.add_argument("--json", type=Path, default=Path(__file__).with_suffix(".json"))
    args = parser.parse_args()
    results = json.loads(args.json.read_text()) if args.json.exists() else {"runs": []}
    have = {(r["cell"], r["seed"]) for r in results["runs"]}
    queue = [(cell, seed) for seed in args.seeds for cell in args.cells if (cell, seed) not in have]

    def one(item):
        index, (cell, seed) = item
        started = time.time()
        run_dir = launch(cell, seed, args.budget, args.out, 7700 + index)
        if run_dir is None:
            print(f"{cell} seed {seed}: no run directory", flush=True)
            return None
        rec = record(cell, seed, run_dir)
        print(f"{cell} seed {seed}: final weights {rec['final_eval']['mean']:.1f} +- {rec['final_eval']['std']:.1f} "
              f"over {EPISODES} episodes ({time.time() - started:.0f} s)", flush=True)
        return rec

    with ThreadPoolExecutor(args.parallel) as pool:
        for rec in pool.map(one, enumerate(queue)):
            if rec is not None:
                results["runs"].append(rec)
                args.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
