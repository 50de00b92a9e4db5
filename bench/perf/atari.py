"""Every Atari config end to end: all services, real ALE frames, the conv network, for N learner steps.

    python bench/perf/atari.py [--steps 200] [--configs configs/atari/*.yaml] [--set KEY=VALUE ...] [--out DIR]

For each config, `zenzero launch CONFIG --set learner.max_steps=N` on a port of its own (the run stops when
the learner has made its N steps; the evaluator plays one whole game at a time), then from the run's
metrics: the collectors' env steps/s and segment bytes/s put on the bus (`segment_bytes_sent`), both over
the whole run, the learner's steps/s (from its first step on), and whether every service ended without
error. Prints one table row per config; exits 1 if any run failed. `--collect DIR` reports the runs an
earlier `--out DIR` holds.
"""

from __future__ import annotations

import argparse
import glob
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from zenzero.bus.session import free_tcp_endpoint
from zenzero.tools.run_log import read_jsonl

ROOT = Path(__file__).resolve().parents[2]


def rate(rows: list[dict], service: str, field: str, *, from_first_growth: bool) -> float | None:
    """Returns the growth per second of a counter summed over a service's senders: from its first sample
    (a run-long average), or from the first sample where it has grown (the learner: after min_size)."""
    series: dict[str, list[tuple[float, float]]] = {}
    for row in rows:
        if row.get("service") == service and field in row:
            series.setdefault(row.get("id", service), []).append((row["time"], float(row[field])))
    total, span = 0.0, 0.0
    for points in series.values():
        if from_first_growth:
            points = [points[0], *[p for p in points if p[1] > points[0][1]]][1:]
        if len(points) >= 2:
            total += points[-1][1] - points[0][1]
            span = max(span, points[-1][0] - points[0][0])
    return total / span if span > 0 else None


def run_one(config: Path, steps: int, extra: list[str], out: Path, max_wall_s: float) -> dict:
    runs_dir = out / config.stem
    cmd = [sys.executable, "-m", "zenzero.cli", "launch", str(config), f"--set=learner.max_steps={steps}",
           f"--set=run.runs_dir={runs_dir}", f"--set=bus.router={free_tcp_endpoint()}",
           f"--set=run.max_wall_s={max_wall_s}", "--set=run.final_eval_timeout_s=0", "--set=evaluator.episodes=1",
           "--set=run.progress_interval_s=30", *[f"--set={o}" for o in extra]]
    code = subprocess.run(cmd, check=False).returncode
    return result(config.stem, runs_dir, steps, code)


def result(name: str, runs_dir: Path, steps: int, code: int = 0) -> dict:
    """Returns the row of the latest run under runs_dir (code: the launcher's exit status)."""
    run_dirs = sorted(runs_dir.glob("*/summary.json"))
    if not run_dirs:
        return {"config": name, "ok": False, "note": f"no run directory (launch exited {code})", "wall_s": 0.0}
    run_dir = run_dirs[-1].parent
    summary = json.loads((run_dir / "summary.json").read_text())
    rows = read_jsonl(run_dir / "metrics.jsonl")
    learner_steps = max((r.get("learner_step", 0) for r in rows if r.get("service") == "learner"), default=0)
    reason = summary.get("reason", "")
    return {
        "config": name, "ok": code == 0 and "learner finished" in reason and learner_steps >= steps,
        "note": reason, "wall_s": summary.get("wall_s", 0.0), "learner_steps": learner_steps,
        "env_steps_per_s": rate(rows, "collector", "env_steps", from_first_growth=False),
        "learner_steps_per_s": rate(rows, "learner", "learner_step", from_first_growth=True),
        "segment_mb_per_s": (rate(rows, "collector", "segment_bytes_sent", from_first_growth=False) or 0.0) / 1e6,
    }


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200, help="learner steps per config")
    parser.add_argument("--configs", nargs="*", default=sorted(glob.glob(str(ROOT / "configs" / "atari" / "*.yaml"))))
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="applied to every config")
    parser.add_argument("--out", type=Path, default=None, help="where the runs go (default: a temp dir)")
    parser.add_argument("--max-wall-s", type=float, default=1200.0, help="a run still going after this long fails")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    parser.add_argument("--collect", type=Path, default=None, help="report the runs an earlier --out holds")
    args = parser.parse_args()
    if args.collect:
        rows = [result(d.name, d, args.steps) for d in sorted(args.collect.iterdir()) if d.is_dir()]
    else:
        out = args.out or Path(tempfile.mkdtemp(prefix="zenzero-atari-"))
        rows = []
        for config in map(Path, args.configs):
            rows.append(run_one(config, args.steps, args.overrides, out, args.max_wall_s))
            print(f"{rows[-1]}", flush=True)
    print(f"\n{'config':<28} {'ok':<4} {'learner steps':>13} {'env steps/s':>11} {'learner steps/s':>15} "
          f"{'segment MB/s':>12} {'wall s':>7}")
    for r in rows:
        print(f"{r['config']:<28} {'yes' if r['ok'] else 'NO':<4} {r.get('learner_steps', 0):>13,} "
              f"{_fmt(r.get('env_steps_per_s'), '.1f'):>11} {_fmt(r.get('learner_steps_per_s'), '.2f'):>15} "
              f"{_fmt(r.get('segment_mb_per_s'), '.3f'):>12} {r['wall_s']:>7.0f}  {'' if r['ok'] else r['note']}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
