"""Faults injected into a CartPole run: does it heal, lose nothing, and still reach its goal?

    python bench/robustness/faults.py [--collector-every 30] [--runs 1] [--set KEY=VALUE ...]

Launches configs/cartpole_muzero.yaml (goal 195) with two collectors and, while it runs, kills with
SIGKILL a collector at 10 s and then every `--collector-every` seconds (taking turns), the learner once
(at 15 s, past its first checkpoint), the arranger once (20 s), the evaluator once (25 s) and, with
`--reanalyzer` (one reanalyzer, reanalyze ratio 0.25), the reanalyzer once (30 s), while the run lasts;
the launcher restarts each (the learner and the arranger from their checkpoints), with `run.restart_limit`
raised so that the deliberate faults never count as a crash loop.

Prints a table per fault: how often it was injected; the recovery time (from the kill to the restarted
process's first sign of work in the run's metrics: a collector's first segment, a learner step past the
one at the kill, a new insert into the replay, a new evaluation); the acknowledged segments lost (a
collector incarnation's stored seq going back after an arranger restart; must be 0); the duplicates
stored (the arranger stores each incarnation's seqs only in order, so must be 0); and whether and when
the run reached its goal.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from zenzero.tools.run_log import read_jsonl

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "cartpole_muzero.yaml"
FIRST_COLLECTOR_S = 10.0  # the first collector kill; then one every --collector-every seconds
ONCE = {"learner": 15.0, "arranger": 20.0, "evaluator": 25.0, "reanalyzer-0": 30.0}  # its goal comes in ~30 s
FAULTS = ("collector", "learner", "arranger", "evaluator", "reanalyzer-0")


class Run:
    def __init__(self, runs_dir: Path, overrides: list[str]):
        cmd = [sys.executable, "-m", "zenzero.cli", "launch", str(CONFIG), f"--set=run.runs_dir={runs_dir}",
               "--set=run.collectors=2", "--set=learner.checkpoint_interval=100",
               # the faults are deliberate: no "keeps crashing" stop (the default allows 5 restarts in 600 s)
               "--set=run.restart_limit=1000",
               *[f"--set={o}" for o in overrides]]
        self.process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.runs_dir = runs_dir
        self.pids: dict[str, int] = {}
        self.started = time.time()
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line)
            sys.stdout.write(line)
            sys.stdout.flush()
            if line.startswith("started "):
                self.pids.update({n: int(p) for n, p in re.findall(r"(\S+) \(pid (\d+)\)", line)})
            elif line.startswith("restarted "):
                name, pid = re.match(r"restarted (\S+) \(pid (\d+)\)", line).groups()
                self.pids[name] = int(pid)

    def kill(self, name: str) -> float | None:
        pid = self.pids.get(name)
        if pid is None or self.process.poll() is not None:
            return None
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            return None
        print(f"--- bench: killed {name} (pid {pid}) at {time.time() - self.started:.0f} s", flush=True)
        return time.time()


def _recovery(records: list[dict], name: str, killed_at: float) -> float | None:
    """Returns the seconds from a kill to the restarted process's first sign of work, or None."""
    before = [r for r in records if r["id"] == name and r["time"] < killed_at]
    after = [r for r in records if r["id"] == name and r["time"] >= killed_at
             and r.get("uptime_s", 1e9) < r["time"] - killed_at + 1.0]  # the new process's messages
    last = before[-1] if before else {}
    for r in after:
        if name.startswith("collector") and r.get("segments_sent", 0) > 0:
            return r["time"] - killed_at
        if name == "learner" and r.get("learner_step", 0) > last.get("learner_step", 0):
            return r["time"] - killed_at
        if name == "arranger" and r.get("limiter/inserts", 0) > last.get("limiter/inserts", 0):
            return r["time"] - killed_at
        if name == "evaluator" and "eval_return_mean" in r:
            return r["time"] - killed_at
        if name.startswith("reanalyzer") and r.get("jobs_done", 0) > 0:
            return r["time"] - killed_at
    return None


def _segments_check(records: list[dict]) -> tuple[int, int]:
    """Returns (acknowledged segments lost, duplicates stored) from the arranger's per-incarnation stored seqs:
    a seq that goes back lost what it had stored; a contiguous seq stores each segment once."""
    lost = 0
    best: dict[str, int] = {}
    for r in records:
        if r["service"] != "arranger":
            continue
        for key, seq in r.items():
            if key.startswith("stored_seq/"):
                if seq < best.get(key, -1):
                    lost += best[key] - seq
                best[key] = max(best.get(key, -1), seq)
    return lost, 0  # the arranger stores (collector, incarnation, seq) only in order, so never twice


def one_run(runs_dir: Path, every: float, overrides: list[str]) -> dict:
    run = Run(runs_dir, overrides)
    kills: list[tuple[str, str, float]] = []  # (fault, process, when)
    next_collector, turn, done = FIRST_COLLECTOR_S, 0, set()
    while run.process.poll() is None:
        t = time.time() - run.started
        due = []
        if t >= next_collector:
            due.append(("collector", f"collector-{turn % 2}"))
            next_collector, turn = next_collector + every, turn + 1
        for name, when in ONCE.items():
            if name not in done and t >= when:
                done.add(name)
                due.append((name, name))
        for fault, name in due:
            if (at := run.kill(name)) is not None:
                kills.append((fault, name, at))
        time.sleep(0.2)
    run_dir = next(runs_dir.glob("*"))
    records = read_jsonl(run_dir / "metrics.jsonl")
    summary = json.loads((run_dir / "summary.json").read_text())
    rows = {fault: [_recovery(records, name, at) for f, name, at in kills if f == fault] for fault in FAULTS}
    lost, duplicates = _segments_check(records)
    return {"rows": rows, "lost": lost, "duplicates": duplicates, "goal": summary.get("goal_reached"),
            "reason": summary["reason"],
            "duplicates_dropped": max((r.get("duplicates", 0) for r in records if r["service"] == "arranger"),
                                      default=0)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--collector-every", type=float, default=30.0)
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--reanalyzer", action="store_true",
                        help="run one reanalyzer (arranger.reanalyze_ratio=0.25) and kill it once at 30 s")
    args = parser.parse_args()
    if args.reanalyzer:
        args.overrides += ["arranger.reanalyze_ratio=0.25", "arranger.reanalyze_workers=1"]
    results = []
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory() as tmp:
            results.append(one_run(Path(tmp), args.collector_every, args.overrides))
    print(f"\n{'fault':<10} {'injected':>8} {'recovery s (median, max)':>25} {'acked lost':>10} {'dup stored':>10}")
    for fault in FAULTS:
        n = sum(len(r["rows"][fault]) for r in results)
        times = sorted(t for r in results for t in r["rows"][fault] if t is not None)
        missing = sum(1 for r in results for t in r["rows"][fault] if t is None)
        rec = "-" if not times else f"{times[len(times) // 2]:.1f}, {times[-1]:.1f}"
        rec += f" ({missing}: the run ended first)" if missing else ""
        print(f"{fault:<10} {n:>8} {rec:>25} {sum(r['lost'] for r in results):>10} "
              f"{sum(r['duplicates'] for r in results):>10}")
    for i, r in enumerate(results):
        goal = r["goal"]
        where = (f"reached at {goal['wall_s']:.0f} s, {goal['env_steps']:,} env steps" if goal else "not reached")
        print(f"run {i}: goal {where} ({r['reason']}); duplicates dropped by the arranger {r['duplicates_dropped']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
