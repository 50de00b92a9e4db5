"""Bad input on every topic, at scale: do the decoders and the services reject it all and stay correct?

    python bench/robustness/fuzz.py [--per-type 100000] [--bus 2000] [--seconds 20]

Two parts.

1. Decoders: for every message type a service accepts, `--per-type` hostile payloads made from a valid
   message (zenzero.testing.fuzz.mutate: random bytes, truncations, flipped bytes, fields dropped, added,
   retyped, reshaped, of the wrong dtype, NaN and infinities, huge or negative numbers, huge strings,
   arrays claiming gigabytes, wrong schema versions and kinds), each decoded and validated against the
   CartPole run's spec as the receiving service does. Counts what was accepted (a mutation that is still a
   valid message), rejected (MessageError, counted by reason) and what raised anything else (a crash: must
   be 0).
2. Services: a quick CartPole run launched as usual, and a hostile session that, for `--seconds`, puts
   `--bus` hostile payloads on each topic the services read (segments, weights, limiter, acks, priorities,
   reanalyze results, control), replays an old segment of a collector, and answers the learner's batch
   queries with hostile batches. Then: every service is still a member, each counted what it dropped
   (`dropped/<kind>` in its metrics), and the run went on (the learner stepped and the collectors played
   after the flood).
"""

from __future__ import annotations

import argparse
import collections
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import zenoh

from zenzero.algorithms import data_spec
from zenzero.bus import topics
from zenzero.bus.messages import (
    Batch,
    Control,
    LimiterState,
    MessageError,
    Priorities,
    ReanalyzeResult,
    Segment,
    SegmentAck,
    Weights,
    decode_message,
)
from zenzero.bus.runtime import reason_key
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.config import load_config
from zenzero.envs.factory import env_spec
from zenzero.testing.fuzz import mutate, valid_messages
from zenzero.tools.run_log import read_jsonl

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "cartpole_muzero.yaml"
QUICK = ["algorithm.num_simulations=8", "collector.num_envs=4", "arranger.min_size=64", "learner.batch_size=32",
         "arranger.reanalyze_ratio=0.5", "arranger.reanalyze_workers=1", "collector.metrics_interval_s=0.5",
         "arranger.metrics_interval_s=0.5", "learner.metrics_interval_s=0.5", "run.goal_return=1000",
         "run.collectors=1", "run.final_eval_timeout_s=0"]


def decoders(per_type: int, seed: int = 0) -> dict:
    config = load_config(CONFIG, ["arranger.min_size=10", "arranger.reanalyze_ratio=0.5", "learner.batch_size=8"])
    spec = data_spec(env_spec(config.env), config)
    rng = np.random.default_rng(seed)
    out = {}
    for kind, message in valid_messages(spec, config).items():
        payload = message.to_bytes()
        counts, reasons, crashes = collections.Counter(), collections.Counter(), []
        start = time.monotonic()
        for _ in range(per_type):
            hostile = mutate(payload, rng)
            try:
                decode_message(hostile, kind, spec)
                counts["accepted"] += 1
            except MessageError as exc:
                counts["rejected"] += 1
                reasons[reason_key(str(exc))] += 1
            except Exception as exc:  # what a service would have died of
                counts["crashed"] += 1
                crashes.append(f"{type(exc).__name__}: {exc}"[:200])
        out[kind.__name__] = {"tried": per_type, **counts, "reasons": len(reasons), "top": reasons.most_common(3),
                              "crashes": crashes[:3], "seconds": time.monotonic() - start}
    return out


def _launch(runs: Path, endpoint: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "zenzero.cli", "launch", str(CONFIG), f"--set=run.runs_dir={runs}",
           f"--set=bus.router={endpoint}", "--set=run.max_wall_s=600", "--set=learner.max_steps=100000",
           *[f"--set={o}" for o in QUICK]]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def services(per_topic: int, seconds: float, seed: int = 0) -> dict:
    config = load_config(CONFIG, QUICK)
    spec = data_spec(env_spec(config.env), config)
    valid = valid_messages(spec, load_config(CONFIG, [*QUICK, "arranger.min_size=10", "learner.batch_size=8"]))
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as tmp:
        runs, endpoint = Path(tmp), free_tcp_endpoint()
        launcher = _launch(runs, endpoint)
        bus = None
        try:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                dirs = list(runs.glob("*"))
                records = read_jsonl(dirs[0] / "metrics.jsonl") if dirs else []
                if any(r["service"] == "learner" and r.get("learner_step", 0) > 0 for r in records):
                    break
                time.sleep(0.5)
            run_dir = dirs[0]
            bus = Bus.open(config.run.name, "client", connect=[endpoint])
            members_before = sorted(bus.members())
            targets = {  # topic key -> the message type whose valid payload its hostile ones start from
                (topics.SEGMENT, "intruder-0"): Segment, (topics.WEIGHTS,): Weights, (topics.LIMITER,): LimiterState,
                (topics.SEGMENT_ACK, "collector-0"): SegmentAck, (topics.PRIORITIES,): Priorities,
                (topics.REANALYZE_RESULT,): ReanalyzeResult, (topics.CONTROL,): Control,
            }
            publishers = {key: bus.session.declare_publisher(bus.key(*key),
                                                             congestion_control=zenoh.CongestionControl.BLOCK)
                          for key in targets}
            batch_answers = bus.queryable(topics.BATCH)
            old = read_jsonl(run_dir / "metrics.jsonl")
            sent = collections.Counter()
            end = time.monotonic() + seconds
            while time.monotonic() < end and any(sent[k] < per_topic for k in targets):
                for key, kind in targets.items():
                    if sent[key] < per_topic:
                        payload = mutate(valid[kind].to_bytes(), rng)
                        if kind is Control and b"stop" in payload:
                            payload = payload.replace(b"stop", b"stap")  # a valid stop would end the run
                        publishers[key].put(payload)
                        sent[key] += 1
                if (query := batch_answers.try_recv()) is not None:
                    query.reply(query.key_expr, mutate(valid[Batch].to_bytes(), rng))
                    sent["batch replies"] += 1
                    query.drop()
            # an old segment of the run's own collector, replayed: a duplicate the arranger drops
            seg = valid[Segment]
            publishers[(topics.SEGMENT, "intruder-0")].put(seg.to_bytes())
            publishers[(topics.SEGMENT, "intruder-0")].put(seg.to_bytes())
            sent["replayed segments"] += 2
            batch_answers.undeclare()
            flood_end = time.time()
            time.sleep(10.0)  # the services go on; their metrics come in
            members_after = sorted(bus.members())
            records = read_jsonl(run_dir / "metrics.jsonl")
        finally:
            if bus is not None:
                bus.close()
            launcher.terminate()
            launcher.wait(timeout=120)
    late = [r for r in records if r["time"] > flood_end + 2.0]
    last: dict = {}
    for r in records:
        last.setdefault(r["id"], {}).update(r)
    dropped = {sender: {k: v for k, v in values.items() if k.startswith("dropped/")} for sender, values in last.items()}
    before_step = max((r.get("learner_step", 0) for r in old if r["service"] == "learner"), default=0)
    before_env = max((r.get("env_steps", 0) for r in old if r["service"] == "collector"), default=0)
    return {"sent": dict((("/".join(k) if isinstance(k, tuple) else k), n) for k, n in sent.items()),
            "members_before": members_before, "members_after": members_after,
            "dropped": {s: d for s, d in dropped.items() if d},
            "learner_step_before": before_step,
            "learner_step_after": max((r.get("learner_step", 0) for r in late if r["service"] == "learner"),
                                      default=0),
            "collector_steps_before": before_env,
            "collector_steps_after": max((r.get("env_steps", 0) for r in late if r["service"] == "collector"),
                                         default=0),
            "exit": launcher.returncode}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--per-type", type=int, default=100_000)
    parser.add_argument("--bus", type=int, default=2000, help="hostile payloads per topic on the live run")
    parser.add_argument("--seconds", type=float, default=20.0, help="at most this long for the bus flood")
    args = parser.parse_args()
    print(f"{'message type':<16} {'tried':>8} {'accepted':>9} {'rejected':>9} {'reasons':>8} {'crashed':>8} "
          f"{'per s':>8}")
    total_crashes = 0
    for name, r in decoders(args.per_type).items():
        total_crashes += r.get("crashed", 0)
        print(f"{name:<16} {r['tried']:>8,} {r.get('accepted', 0):>9,} {r.get('rejected', 0):>9,} "
              f"{r['reasons']:>8} {r.get('crashed', 0):>8} {r['tried'] / r['seconds']:>8,.0f}")
        for crash in r["crashes"]:
            print(f"    crash: {crash}")
    print(f"decoder crashes: {total_crashes}")
    if args.bus:
        r = services(args.bus, args.seconds)
        print("\nhostile payloads put on the live run:", r["sent"])
        print("members before:", r["members_before"])
        print("members after: ", r["members_after"])
        for sender, d in r["dropped"].items():
            print(f"  {sender} dropped: {d}")
        print(f"learner step {r['learner_step_before']} before the flood, {r['learner_step_after']} after it; "
              f"collector env steps {r['collector_steps_before']} before, {r['collector_steps_after']} after")
        crashed = sorted(set(r["members_before"]) - set(r["members_after"]))
        print(f"services crashed: {len(crashed)} {crashed}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
