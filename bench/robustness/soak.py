"""A long run under load: is memory stable, is every segment accounted for, does the limiter hold its band?

    python bench/robustness/soak.py [--minutes 10] [--collectors 32] [--ratio 4]

The real arranger and the real learner (CartPole's MLP, as their own processes, over the real bus) and
`--collectors` simulated collectors (threads of this process: fake segments of 50 positions, at up to one a
second each, holding what is not acknowledged and pausing while the limiter closes inserts), for
`--minutes`, with a replay small enough to evict. Every 10 s it samples the resident memory (VmRSS) of the
arranger, the learner and this process. At the end it prints each one's RSS after the warm-up (the first
minute) and at the end, and the growth (goal: under 10%); the segments produced, stored (acknowledged) and
still in flight; the positions inserted, held and evicted (inserted = held + evicted); and whether every
limiter state past the minimum size stayed inside the band around `--ratio` (give or take one segment and
one batch).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import zenoh

from zenzero.bus import topics
from zenzero.bus.messages import LimiterState, Metrics, decode_message
from zenzero.bus.session import Bus, free_tcp_endpoint
from zenzero.config import load_config
from zenzero.replay.rate_limiter import build_limiter
from zenzero.testing.peers import Collector, Regime, start_arranger, wait_for_member

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "cartpole_muzero.yaml"
SEGMENT, MIN_SIZE, CAPACITY, BATCH = 50, 2000, 20_000, 64
WARMUP_S, SAMPLE_S = 60.0, 10.0


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--collectors", type=int, default=32)
    parser.add_argument("--ratio", type=float, default=4.0, help="arranger.replay_ratio")
    args = parser.parse_args()

    endpoint, name = free_tcp_endpoint(), "soak"
    overrides = [f"bus.router={endpoint}", f"run.name={name}", f"arranger.replay_ratio={args.ratio}",
                 f"arranger.min_size={MIN_SIZE}", f"arranger.capacity={CAPACITY}",
                 f"collector.segment_length={SEGMENT}", f"learner.batch_size={BATCH}", "arranger.metrics_interval_s=1",
                 "learner.metrics_interval_s=1", "arranger.limiter_interval_s=0.2", "learner.max_steps=0",
                 "learner.checkpoint_interval=1000000"]
    limiter = build_limiter(load_config(CONFIG, overrides))
    router = Bus.open(name, "router", listen=[endpoint])
    states: list[LimiterState] = []
    last: dict[str, dict] = {}
    stop = threading.Event()
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "arranger.log"
        arranger = start_arranger(CONFIG, endpoint, overrides, log)
        learner_log = (Path(tmp) / "learner.log").open("w")
        learner = subprocess.Popen([sys.executable, "-m", "zenzero.cli", "learner", "--config", str(CONFIG),
                                    "--connect", endpoint, "--id", "learner", "--run-dir", tmp,
                                    *[f"--set={o}" for o in overrides]], stdout=learner_log, stderr=subprocess.STDOUT)
        lim_sub = router.session.declare_subscriber(router.key(topics.LIMITER), zenoh.handlers.FifoChannel(100_000))
        met_sub = router.session.declare_subscriber(router.key(topics.METRICS, "**"),
                                                    zenoh.handlers.FifoChannel(10_000))
        peers = Bus.open(name, "client", connect=[endpoint])
        samples: dict[str, list[tuple[float, float]]] = {"arranger": [], "learner": [], "collectors (this process)": []}
        pids = {"arranger": arranger.pid, "learner": learner.pid, "collectors (this process)": os.getpid()}
        sims = []
        try:
            wait_for_member(router, "arranger", arranger, log)
            sims = [Collector(peers, f"sim-{i}", SEGMENT, (4,), 2, 1.0, stop) for i in range(args.collectors)]
            for t in sims:
                t.start()
            start = time.monotonic()
            end, next_sample = start + args.minutes * 60, start
            while time.monotonic() < end:
                now = time.monotonic()
                if now >= next_sample:
                    for who, pid in pids.items():
                        samples[who].append((now - start, rss_mb(pid)))
                    next_sample += SAMPLE_S
                    produced = sum(c.sent for c in sims)
                    print(f"[{now - start:5.0f} s] segments produced {produced:,} | arranger "
                          f"{samples['arranger'][-1][1]:.0f} MB | learner {samples['learner'][-1][1]:.0f} MB | "
                          f"learner step {last.get('learner', {}).get('learner_step', 0):,}", flush=True)
                    if arranger.poll() is not None or learner.poll() is not None:
                        raise RuntimeError("the arranger or the learner exited; see their logs in " + tmp)
                while (s := lim_sub.try_recv()) is not None:
                    states.append(decode_message(s.payload.to_bytes(), LimiterState))
                while (s := met_sub.try_recv()) is not None:
                    m = decode_message(s.payload.to_bytes(), Metrics)
                    last.setdefault(m.service, {}).update(m.values)
                time.sleep(0.05)
            stop.set()
            for t in sims:
                t.join(timeout=10)
            time.sleep(3.0)  # the last acks and metrics
            while (s := met_sub.try_recv()) is not None:
                m = decode_message(s.payload.to_bytes(), Metrics)
                last.setdefault(m.service, {}).update(m.values)
        finally:
            stop.set()
            peers.close()
            for p in (arranger, learner):
                p.terminate()
                p.wait(timeout=30)
            router.close()
    print(f"\n{'process':<26} {'RSS after warm-up MB':>21} {'RSS at the end MB':>18} {'growth':>8}")
    for who, points in samples.items():
        warm = next((mb for t, mb in points if t >= WARMUP_S), points[0][1])
        final = points[-1][1]
        print(f"{who:<26} {warm:>21.0f} {final:>18.0f} {(final - warm) / warm:>8.1%}")
    produced = sum(c.sent for c in sims)
    acked = sum(c.acked + 1 for c in sims)
    a = last.get("arranger", {})
    print(f"\nsegments produced {produced:,}, stored (acknowledged) {acked:,}, in flight at the stop "
          f"{produced - acked:,}")
    inserted, held, evicted = (a.get(k, 0) for k in ("inserted_positions", "replay_positions", "evicted_positions"))
    print(f"positions inserted {inserted:,} = held {held:,} + evicted {evicted:,} "
          f"({'holds' if inserted == held + evicted else 'does NOT hold'}); positions produced "
          f"{produced * SEGMENT:,}, acknowledged {acked * SEGMENT:,}")
    regime = Regime(states, limiter, MIN_SIZE)
    print(f"limiter: {len(states):,} states, measured ratio {regime.measured:.2f} (target {args.ratio}); inside its "
          f"band throughout: {regime.inside(SEGMENT, BATCH)}; learner step "
          f"{last.get('learner', {}).get('learner_step')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
