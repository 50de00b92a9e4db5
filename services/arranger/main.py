"""Arranger: stores the collectors' segments exactly once, keeps samples per insert in its band, and
answers the learner's batch requests; see zenzero.arranger for the logic."""

from __future__ import annotations

import time
from collections import deque
from pathlib import Path

import numpy as np

from zenzero import bus as topics
from zenzero.arranger import Arranger
from zenzero.arranger_store import ArrangerStore, StoreError
from zenzero.config import Config
from zenzero.envs import env_spec
from zenzero.messages import BatchRequest, LimiterState, Priorities, ReanalyzeResult, Segment, SegmentAck
from zenzero.service import ServiceRuntime

MAX_SEGMENTS_PER_TURN = 64
INSERT_TURN_S = 0.01  # at most this long inserting before looking at batch requests again
QUERY_MAX_AGE_S = 30.0


def run(config: Config, ident: str | None, connect: list[str] | None, run_dir: str | None = None) -> int:
    spec = env_spec(config.env)
    store = ArrangerStore(Path(run_dir) / "arranger") if run_dir else None
    runtime = ServiceRuntime("arranger", ident, config, connect)
    arranger = None
    try:
        arranger = Arranger(spec, config, store, log=runtime.log, rng=np.random.default_rng(config.run.seed + 20_000))
        try:
            restored = arranger.restore(spec)
        except (StoreError, ValueError, KeyError) as exc:
            runtime.log.error("cannot restore the arranger from %s: %s (move it away to start empty)",
                              store.dir if store else "-", exc)
            return 2
        if store is not None:
            runtime.log.info("restored %d positions (%d segments re-read from the log) from %s",
                             arranger.replay.num_positions, restored, store.dir)
        if config.arranger.dataset_in:
            try:
                loaded = arranger.load_dataset(config.arranger.dataset_in, spec)
            except ValueError as exc:
                runtime.log.error("%s", exc)
                return 2
            runtime.log.info("loaded %d segments (%d positions in the replay) from the dataset %s", loaded,
                             arranger.replay.num_positions, config.arranger.dataset_in)
        acfg = config.arranger
        segments = runtime.bus.subscriber(topics.SEGMENT, "*", capacity=1024)
        priorities = runtime.bus.subscriber(topics.PRIORITIES, capacity=4096)
        batches = runtime.bus.queryable(topics.BATCH)
        jobs = runtime.bus.queryable(topics.REANALYZE_JOB)
        results = runtime.bus.subscriber(topics.REANALYZE_RESULT, capacity=64)
        limiter_pub = runtime.bus.publisher(topics.LIMITER, reliable=False)
        ack_pubs: dict[str, object] = {}
        waiting: deque = deque()  # batch queries held while sampling is closed
        last_metrics = last_limiter = last_snapshot = time.monotonic()
        last_flags = None
        while runtime.running:
            busy = False
            # batches first: the learner waits on them; inserting can take the rest of the turn
            while (query := batches.try_recv()) is not None:
                busy = True
                request = runtime.receive_payload(query.payload.to_bytes() if query.payload else b"", BatchRequest)
                if request is None:
                    query.reply_err(b"malformed batch request")
                else:
                    waiting.append((query, request, time.monotonic()))
            while waiting and arranger.batch_available(waiting[0][1].batch_size):
                query, request, _ = waiting.popleft()
                query.reply(query.key_expr, arranger.next_batch(request.batch_size, runtime.ident).to_bytes())
            while (query := jobs.try_recv()) is not None:
                busy = True
                job = arranger.make_job(runtime.ident, time.monotonic())
                if job is None:
                    query.reply_err(b"no reanalyze work now")
                else:
                    query.reply(query.key_expr, job.to_bytes())
            while (sample := results.try_recv()) is not None:
                busy = True
                result = runtime.receive(sample, ReanalyzeResult, spec)
                if result is not None and not arranger.complete_job(result):
                    runtime.drops.drop(ReanalyzeResult.KIND, f"job {result.job_id} is unknown or does not match")
            while waiting and time.monotonic() - waiting[0][2] > QUERY_MAX_AGE_S:
                waiting.popleft()[0].reply_err(b"sampling stayed closed")
            while (sample := priorities.try_recv()) is not None:
                busy = True
                message = runtime.receive(sample, Priorities)
                if message is not None:
                    arranger.update_priorities(message)
            turn_end = time.monotonic() + INSERT_TURN_S
            for _ in range(MAX_SEGMENTS_PER_TURN):
                if len(arranger.pending) >= acfg.max_pending_segments or time.monotonic() > turn_end:
                    break  # hold: the zenoh channel fills and the collectors' BLOCK publishers wait
                sample = segments.try_recv()
                if sample is None:
                    break
                busy = True
                payload = sample.payload.to_bytes()
                segment = runtime.receive_payload(payload, Segment, spec)
                if segment is not None:
                    arranger.offer(segment, payload)
            arranger.store_pending()
            for cid, inc, seq in arranger.acks():
                if cid not in ack_pubs:
                    ack_pubs[cid] = runtime.bus.publisher(topics.SEGMENT_ACK, cid, reliable=True)
                ack_pubs[cid].put(SegmentAck(sender=runtime.ident, collector_id=cid, incarnation=inc, seq=seq).to_bytes())
            now = time.monotonic()
            fields = arranger.limiter_fields()
            flags = (fields["insert_open"], fields["sample_open"])
            if flags != last_flags or now - last_limiter >= acfg.limiter_interval_s:
                limiter_pub.put(LimiterState(sender=runtime.ident, **fields).to_bytes())
                last_flags, last_limiter = flags, now
            if now - last_metrics >= acfg.metrics_interval_s:
                runtime.publish_metrics({**arranger.metrics(), "batch_requests_waiting": len(waiting)})
                last_metrics = now
            if store is not None and now - last_snapshot >= acfg.snapshot_interval_s:
                arranger.snapshot()
                last_snapshot = time.monotonic()
            if not busy:
                time.sleep(0.002)
        arranger.snapshot()
        runtime.publish_metrics(arranger.metrics())
        return 0
    finally:
        if store is not None:
            store.close()
        if arranger is not None:
            arranger.close()
        runtime.close()
