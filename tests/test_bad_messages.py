"""Every service counts and drops the messages it cannot decode or validate, and keeps running."""

from __future__ import annotations

import time

import msgpack
import numpy as np
from conftest import MetricsWatcher, quick_config_file, start_service, stop

from zenzero.bus import topics
from zenzero.bus.messages import SCHEMA_VERSION, Batch, BatchRequest, Control, ReanalyzeResult, Segment, Weights


def _garbage(valid_kind: str) -> list[bytes]:
    return [b"\x00\xffnot msgpack", msgpack.packb([1, 2, 3]), msgpack.packb({"schema": 99, "kind": valid_kind}),
            msgpack.packb({"schema": SCHEMA_VERSION, "kind": "something-else"})]


def _bad_segments() -> list[bytes]:
    t = 4
    good = dict(sender="evil", collector_id="evil", seq=0, model_version=0,
                obs=np.zeros((t + 1, 4), np.float32), actions=np.zeros(t, np.int64), rewards=np.ones(t, np.float32),
                root_values=np.zeros(t + 1, np.float32), policies=np.full((t, 2), 0.5, np.float32),
                legal_masks=np.ones((t, 2), bool), to_play=np.full(t + 1, -1, np.int8), num_positions=t,
                terminated=True, incarnation=1)
    nan_obs = np.zeros((t + 1, 4), np.float32)
    nan_obs[2, 1] = np.nan
    illegal = np.ones((t, 2), bool)
    illegal[1, 0] = False  # action 0 is played at every position
    variants = [dict(obs=nan_obs), dict(obs=np.zeros((t + 1, 3), np.float32)), dict(actions=np.full(t, 7, np.int64)),
                dict(policies=np.full((t, 2), 0.9, np.float32)), dict(num_positions=t + 1),
                dict(rewards=np.ones(t, np.float64)),
                # the fields of schema 3
                dict(actions=np.zeros(t, np.float32)), dict(actions=np.zeros((t, 2), np.int64)),
                dict(to_play=np.zeros(t + 1, np.int8)),            # CartPole has one player: -1
                dict(legal_masks=np.ones((t, 3), bool)), dict(legal_masks=illegal),
                dict(sampled_actions=np.zeros((t, 2), np.int64)),  # no sampled search in this run
                dict(chance_outcomes=np.zeros(t, np.int64))]       # CartPole exposes no chance
    return _garbage("segment") + [Segment(**{**good, **v}).to_bytes() for v in variants]


def _bad_weights() -> list[bytes]:
    nan = np.full((3, 3), np.nan, np.float32)
    return _garbage("weights") + [
        Weights(sender="evil", version=10**6, learner_step=10**6, params={"representation.0.weight": nan}).to_bytes(),
        Weights(sender="evil", version=10**6, learner_step=10**6, params={"nope": np.zeros(2, np.float32)}).to_bytes(),
    ]


def _bad_reanalyze_results() -> list[bytes]:
    good = dict(sender="evil", job_id=0, model_version=0, policies=np.full((3, 2), 0.5, np.float32),
                values=np.zeros(2, np.float32))
    variants = [dict(values=np.full(2, np.nan, np.float32)), dict(policies=np.full((3, 2), 0.7, np.float32)),
                dict(values=np.zeros((2, 1), np.float32)), dict(sampled_actions=np.zeros((3, 2), np.int64)),
                dict(job_id=12345)]  # the last: no such job
    return _garbage("reanalyze-result") + [ReanalyzeResult(**{**good, **v}).to_bytes() for v in variants]


def test_every_service_drops_bad_messages_and_keeps_running(router, tmp_path):
    endpoint, run, bus = router
    config = quick_config_file(tmp_path, run, endpoint, ["evaluator.min_interval_s=0.5"])
    watcher = MetricsWatcher(bus)
    procs = {name: start_service(name, config, name, tmp_path)
             for name in ("arranger", "learner", "collector", "evaluator")}
    try:
        assert watcher.wait(lambda m: m.get("collector", {}).get("model_version", 0) > 0
                            and m.get("arranger", {}).get("batches_served", 0) > 0
                            and "eval_return_mean" in m.get("evaluator", {}), 120), watcher.latest

        segments = bus.publisher(topics.SEGMENT, "evil", reliable=True)
        weights = bus.publisher(topics.WEIGHTS, reliable=True)
        control = bus.publisher(topics.CONTROL, reliable=True)
        for payload in _bad_segments():
            segments.put(payload)
        for payload in _bad_weights():
            weights.put(payload)
        results = bus.publisher(topics.REANALYZE_RESULT, reliable=True)
        for payload in _bad_reanalyze_results():
            results.put(payload)
        unknown_command = Control(sender="evil", command="stop").to_bytes().replace(b"stop", b"nope")
        for payload in _garbage("control") + [unknown_command]:
            control.put(payload)
        unknown_extra = BatchRequest(sender="evil", batch_size=8, extras=["everything"]).to_bytes()
        for payload in _garbage("batch-request") + [b"", unknown_extra]:
            list(bus.get(topics.BATCH, payload=payload, timeout=5))

        def dropped(m):
            return (m["arranger"].get("dropped/segment", 0) >= len(_bad_segments())
                    and m["arranger"].get("dropped/reanalyze-result", 0) >= len(_bad_reanalyze_results())
                    and m["arranger"].get("dropped/batch-request", 0) >= 6
                    and all(m[s].get("dropped/control", 0) >= 5 for s in procs)
                    and all(m[s].get("dropped/weights", 0) >= len(_bad_weights()) - 1
                            for s in ("collector", "evaluator")))

        assert watcher.wait(dropped, 30), watcher.latest
        # ... and by reason: the bad segments' reasons add up to the segments dropped
        arranger = watcher.latest["arranger"]
        reasons = {k: v for k, v in arranger.items() if k.startswith("dropped_by/segment/")}
        assert len(reasons) >= 5 and sum(reasons.values()) == arranger["dropped/segment"], reasons
        assert "dropped_by/segment/schema_version_this_build_reads" in reasons
        served = watcher.latest["arranger"]["batches_served"]
        steps = watcher.latest["collector"]["env_steps"]
        assert watcher.wait(lambda m: m["arranger"]["batches_served"] > served
                            and m["collector"]["env_steps"] > steps, 30)
        assert all(p.poll() is None for p in procs.values()), {n: p.poll() for n, p in procs.items()}
    finally:
        codes = {name: stop(p) for name, p in procs.items()}
    assert all(code == 0 for code in codes.values()), codes


def test_learner_drops_bad_batches_and_keeps_running(router, tmp_path):
    endpoint, run, bus = router
    config = quick_config_file(tmp_path, run, endpoint)
    watcher = MetricsWatcher(bus)
    token = bus.alive_token("arranger", "fake")
    batches = bus.queryable(topics.BATCH)
    b, k = 32, 5
    nan_obs = np.zeros((b, 4), np.float32)
    nan_obs[0, 0] = np.inf
    good = dict(sender="evil", batch_id=0, obs=np.zeros((b, 4), np.float32), actions=np.zeros((b, k), np.int64),
                target_rewards=np.zeros((b, k), np.float32), reward_weights=np.zeros((b, k), np.float32),
                target_policies=np.full((b, k + 1, 2), 0.5, np.float32), policy_weights=np.ones((b, k + 1), np.float32),
                target_values=np.zeros((b, k + 1), np.float32), value_weights=np.ones((b, k + 1), np.float32),
                to_play=np.full((b, k + 1), -1, np.int8), positions=np.zeros(b, np.int64),
                importance_weights=np.ones(b, np.float32))
    variants = [dict(obs=nan_obs), dict(actions=np.full((b, k), 2, np.int64)),
                dict(target_policies=np.full((b, k + 1, 2), 0.7, np.float32)),
                dict(to_play=np.ones((b, k + 1), np.int8)), dict(importance_weights=-np.ones(b, np.float32)),
                dict(unroll_obs=np.full((b, k, 4), np.nan, np.float32)),
                dict(bootstrap_obs=np.zeros((b, k + 1, 4), np.float32)),  # without its partials and discounts
                dict(bootstrap_obs=np.zeros((b, k + 1, 4), np.float32), value_partials=np.zeros((b, k + 1), np.float32),
                     bootstrap_discounts=np.full((b, k + 1), 3.0, np.float32)),
                dict(sampled_actions=np.zeros((b, k + 1, 2), np.int64)),
                dict(chance_outcomes=np.zeros((b, k), np.int64))]
    bad = _garbage("batch") + [Batch(**{**good, **v}).to_bytes() for v in variants]
    learner = start_service("learner", config, "learner", tmp_path)
    try:
        answered = 0
        deadline = time.monotonic() + 60
        while answered < len(bad) * 2 and time.monotonic() < deadline:
            query = batches.try_recv()
            if query is None:
                time.sleep(0.01)
                continue
            query.reply(query.key_expr, bad[answered % len(bad)])
            answered += 1
        assert answered == len(bad) * 2
        assert watcher.wait(lambda m: m.get("learner", {}).get("dropped/batch", 0) >= len(bad) * 2, 30), watcher.latest
        assert learner.poll() is None
        assert watcher.latest["learner"]["learner_step"] == 0
    finally:
        code = stop(learner)
        token.undeclare()
    assert code == 0
