"""Reanalyze: fresh policy targets and value bootstraps computed by worker processes with the newest weights."""

from __future__ import annotations

import logging
import time

import numpy as np
from conftest import CARTPOLE, QUICK, MetricsWatcher, quick_config_file, start_service, stop

from zenzero.bus.messages import ReanalyzeResult, Segment
from zenzero.config import load_config
from zenzero.replay.arranger import Arranger
from zenzero.specs import DataSpec
from zenzero.testing.fakes import segment

SPEC = DataSpec.discrete((4,), 2)


def _segment(seq: int, t: int = 6) -> Segment:
    return segment(SPEC, t, seq=seq, incarnation=1,
                   obs=np.arange((t + 1) * 4, dtype=np.float32).reshape(t + 1, 4) + 1000 * seq,
                   actions=np.zeros(t, np.int64), root_values=np.full(t + 1, 7.0, np.float32))


def _expected_values(row: int, t: int, unroll: int, td: int, discount: float, value: float) -> list[float]:
    """n-step targets of a terminated episode of t unit rewards whose every search value is `value`."""
    out = []
    for pos in range(row, row + unroll + 1):
        steps = max(0, min(td, t - pos))
        target = sum(discount**i for i in range(steps))
        if pos < t and pos + td < t:
            target += discount**td * value
        out.append(target)
    return out


def test_a_job_replaces_the_targets_of_its_share_of_the_batch():
    overrides = ["arranger.min_size=10", "learner.batch_size=8", "arranger.reanalyze_ratio=0.5",
                 "arranger.prioritized=false"]
    config = load_config(CARTPOLE, overrides)
    arranger = Arranger(SPEC, config, None, log=logging.getLogger("t"), rng=np.random.default_rng(0))
    for seq in range(4):
        arranger.offer(_segment(seq, t=10), b"")
    arranger.store_pending()
    job = arranger.make_job("a", now=0.0)
    batch, mask, share = (getattr(arranger.jobs[job.job_id], name) for name in ("batch", "policy_mask", "share"))
    assert mask.shape == (4, 6) and len(job.obs) == mask.sum()
    assert set(share) == set(np.argsort(batch.positions)[:4])  # the oldest half of the batch
    rest = np.setdiff1d(np.arange(8), share)
    algo = config.algorithm
    rows = batch.positions % arranger.replay.rows
    segment_rows = rows % 11  # each 10-step segment takes 11 rows, from row 0
    # stored search values (7) bootstrap the batch as sampled
    for i in range(8):
        assert np.allclose(batch.target_values[i], _expected_values(segment_rows[i], 10, algo.unroll_steps,
                                                                    algo.td_steps, algo.discount, 7.0), atol=1e-5)
    # only unroll positions with a step of the episode n steps on bootstrap
    assert len(job.value_obs) == sum(1 for r in segment_rows[share] for k in range(6) if r + k + 5 < 10) > 0
    # the job's observations are those of the unrolled positions of the reanalyzed share, with their legal
    # masks and players
    rows = batch.positions[share] % arranger.replay.rows
    assert np.array_equal(job.obs[: mask[0].sum()], arranger.replay.obs[rows[0] + np.flatnonzero(mask[0])])
    assert job.legal_masks.shape == (len(job.obs), 2) and (job.to_play == -1).all()
    job.validate(SPEC)
    fresh = np.tile(np.array([1.0, 0.0], np.float32), (len(job.obs), 1))
    values = np.full(len(job.value_obs), 100.0, np.float32)
    result = ReanalyzeResult(sender="w", job_id=job.job_id, model_version=3, policies=fresh, values=values)
    assert arranger.complete_job(result)
    assert not arranger.complete_job(result)
    served = arranger.next_batch(8, "a")
    assert np.array_equal(served.target_policies[share][mask], fresh)
    assert np.allclose(served.target_policies[rest][batch.policy_weights[rest] > 0], 0.5)
    for i in range(8):  # fresh values bootstrap the reanalyzed half, stored ones the rest
        value = 100.0 if i in share else 7.0
        assert np.allclose(served.target_values[i], _expected_values(segment_rows[i], 10, algo.unroll_steps,
                                                                     algo.td_steps, algo.discount, value), atol=1e-4)
    assert arranger.counts["reanalyzed_batches"] == 1 and arranger.counts["batches_served"] == 1
    assert not arranger.batch_available(8)  # nothing ready: the learner waits for the workers
    waiting = Arranger(SPEC, load_config(CARTPOLE, [*overrides, "arranger.reanalyze_wait=false"]), None,
                       log=logging.getLogger("t"), rng=np.random.default_rng(0))
    for seq in range(4):
        waiting.offer(_segment(seq, t=10), b"")
    waiting.store_pending()
    assert waiting.batch_available(8)  # unless told to serve a plain batch instead
    plain = waiting.next_batch(8, "a")
    assert np.allclose(plain.target_policies[plain.policy_weights > 0], 0.5)
    # a result with the wrong number of values is refused, and its job dropped
    job = arranger.make_job("a", now=0.0)
    n = len(job.value_obs)
    assert not arranger.complete_job(ReanalyzeResult(sender="w", job_id=job.job_id, model_version=3,
                                                     policies=np.full((len(job.obs), 2), 0.5, np.float32),
                                                     values=np.zeros(n + 1, np.float32)))
    assert job.job_id not in arranger.jobs and not arranger.ready


def test_after_the_ring_wraps_the_oldest_positions_are_reanalyzed():
    """Stratified sampling returns positions in row order; once the ring wraps, the lowest rows hold the
    newest segments, so the first rows of a batch would be the newest positions, not the oldest."""
    config = load_config(CARTPOLE, ["arranger.min_size=10", "arranger.capacity=40", "learner.batch_size=16",
                                    "arranger.reanalyze_ratio=0.25", "arranger.prioritized=false"])
    arranger = Arranger(SPEC, config, None, log=logging.getLogger("t"), rng=np.random.default_rng(1))
    wrapped = 0
    for seq in range(200):
        arranger.offer(_segment(seq, t=10), b"")
        arranger.store_pending()
        if arranger.replay.lap == 0 or seq % 10:
            continue
        job = arranger.make_job("a", now=0.0)
        pending = arranger.jobs.pop(job.job_id)
        ids = pending.batch.positions
        assert np.sort(ids[pending.share]).tolist() == np.sort(ids)[:4].tolist()  # the four oldest
        wrapped += not np.array_equal(np.sort(ids[:4]), np.sort(ids)[:4])  # the first four were not
    assert wrapped > 0


def test_reanalyzer_processes_feed_the_learner(router, tmp_path):
    endpoint, run, bus = router
    config = quick_config_file(tmp_path, run, endpoint, ["arranger.reanalyze_ratio=0.5"])
    watcher = MetricsWatcher(bus)
    procs = [start_service(name, config, name, tmp_path)
             for name in ("arranger", "learner", "collector", "reanalyzer")]
    try:
        assert watcher.wait(lambda m: m.get("arranger", {}).get("reanalyzed_batches", 0) >= 20
                            and m.get("reanalyzer", {}).get("jobs_done", 0) >= 20
                            and m.get("reanalyzer", {}).get("model_version", 0) > 0, 120), watcher.latest
        assert watcher.latest["learner"]["learner_step"] > 0
    finally:
        codes = [stop(p) for p in procs]
    assert codes == [0, 0, 0, 0]


def test_a_learner_waiting_for_reanalyzed_batches_still_answers_a_late_joiners_weights_query():
    """The learner waits for reanalyzed batches that no worker makes yet; a reanalyzer that joins then, after
    the weights' only publication so far, must still get them by query, or the run would never start."""
    from zenzero.bus import topics
    from zenzero.bus.messages import Weights, decode_message
    from zenzero.bus.session import Bus
    from zenzero.local import LocalRun

    config = load_config(CARTPOLE, [*QUICK, "arranger.reanalyze_ratio=0.5", f"run.name=late-{time.monotonic_ns()}"])
    with LocalRun(config, services=("arranger", "learner", "collector")) as run:
        assert run.wait(lambda m: m.get("arranger", {}).get("replay_positions", 0) >= 64, timeout=60), run.errors
        time.sleep(1.0)  # the learner has asked for a batch, which the arranger holds for the workers
        started = time.monotonic()
        replies = [r for r in Bus(config.run.name, run.session).get(topics.WEIGHTS_LATEST, timeout=2.0)
                   if r.ok is not None]
        assert replies and time.monotonic() - started < 2.0
        assert decode_message(replies[0].ok.payload.to_bytes(), Weights).version == 0
        assert run.metrics.get("learner", {}).get("learner_step", 0) == 0
