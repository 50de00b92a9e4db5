"""Arranger: stores the collectors' segments exactly once, keeps samples per insert in its band, and
answers the learner's batch requests and the reanalyzers' job requests; see zenzero.replay.arranger for
the logic. Each turn of the loop is a sequence of named steps, batches first (the learner waits on them)."""

from __future__ import annotations

import time
from collections import deque

import numpy as np

from zenzero.bus import topics
from zenzero.bus.messages import BatchRequest, LimiterState, Priorities, ReanalyzeResult, Segment, SegmentAck
from zenzero.bus.runtime import ServiceRuntime
from zenzero.config import ConfigError
from zenzero.config.seeds import service_seed
from zenzero.replay.arranger import Arranger
from zenzero.replay.store import ArrangerStore, StoreError

MAX_SEGMENTS_PER_TURN = 64
INSERT_TURN_S = 0.01  # at most this long inserting before looking at batch requests again
QUERY_MAX_AGE_S = 30.0


class ArrangerService:
    """The arranger's topics, and one step of its loop per method; each step returns whether it did work."""

    def __init__(self, runtime: ServiceRuntime, arranger: Arranger):
        self.runtime, self.arranger = runtime, arranger
        self.config = runtime.config.arranger
        bus = runtime.bus
        self.segments = bus.subscriber(topics.SEGMENT, "*", capacity=1024)
        self.priorities = bus.subscriber(topics.PRIORITIES, capacity=4096)
        self.batches = bus.queryable(topics.BATCH)
        self.jobs = bus.queryable(topics.REANALYZE_JOB)
        self.results = bus.subscriber(topics.REANALYZE_RESULT, capacity=64)
        self.limiter = bus.publisher(topics.LIMITER, reliable=False)
        self.ack_publishers: dict[str, object] = {}
        self.waiting: deque = deque()  # batch queries held while sampling is closed
        self.limiter_timer = runtime.every(self.config.limiter_interval_s)
        self.last_flags = None

    def serve_batches(self) -> bool:
        """Takes new batch requests and answers the waiting ones the limiter lets through (the oldest first);
        requests that waited too long get an error."""
        busy = False
        while (query := self.batches.try_recv()) is not None:
            busy = True
            request = self.runtime.receive_payload(query.payload.to_bytes() if query.payload else b"", BatchRequest)
            if request is None:
                query.reply_err(b"malformed batch request")
            else:
                self.waiting.append((query, request, time.monotonic()))
        while self.waiting and self.arranger.batch_available(self.waiting[0][1].batch_size):
            query, request, _ = self.waiting.popleft()
            batch = self.arranger.next_batch(request.batch_size, self.runtime.ident, request.extras)
            query.reply(query.key_expr, batch.to_bytes())
        while self.waiting and time.monotonic() - self.waiting[0][2] > QUERY_MAX_AGE_S:
            self.waiting.popleft()[0].reply_err(b"sampling stayed closed")
        return busy

    def serve_jobs(self) -> bool:
        """Answers reanalyze workers' job requests with a job, or an error when there is no work now."""
        busy = False
        while (query := self.jobs.try_recv()) is not None:
            busy = True
            job = self.arranger.make_job(self.runtime.ident, time.monotonic())
            if job is None:
                query.reply_err(b"no reanalyze work now")
            else:
                query.reply(query.key_expr, job.to_bytes())
        return busy

    def take_results(self) -> bool:
        """Puts reanalyze results into their batches (a result for no known job is counted as dropped)."""
        busy = False
        while (sample := self.results.try_recv()) is not None:
            busy = True
            result = self.runtime.receive(sample, ReanalyzeResult, self.runtime.spec)
            if result is not None and not self.arranger.complete_job(result):
                self.runtime.drops.drop(ReanalyzeResult.KIND, f"job {result.job_id} is unknown or does not match")
        return busy

    def take_priorities(self) -> bool:
        busy = False
        while (sample := self.priorities.try_recv()) is not None:
            busy = True
            message = self.runtime.receive(sample, Priorities)
            if message is not None:
                self.arranger.update_priorities(message)
        return busy

    def take_segments(self) -> bool:
        """Takes segments for at most INSERT_TURN_S, then stores those the limiter lets in. While too many
        wait, it takes none: the zenoh channel fills and the collectors' BLOCK publishers wait."""
        busy = False
        turn_end = time.monotonic() + INSERT_TURN_S
        for _ in range(MAX_SEGMENTS_PER_TURN):
            if len(self.arranger.pending) >= self.config.max_pending_segments or time.monotonic() > turn_end:
                break
            sample = self.segments.try_recv()
            if sample is None:
                break
            busy = True
            payload = sample.payload.to_bytes()
            segment = self.runtime.receive_payload(payload, Segment, self.runtime.spec)
            if segment is not None:
                self.arranger.offer(segment, payload)
        self.arranger.store_pending()
        return busy

    def send_acks(self) -> None:
        """Acknowledges what is stored durably, on each collector's own topic."""
        for cid, inc, seq in self.arranger.acks():
            if cid not in self.ack_publishers:
                self.ack_publishers[cid] = self.runtime.bus.publisher(topics.SEGMENT_ACK, cid, reliable=True)
            ack = SegmentAck(sender=self.runtime.ident, collector_id=cid, incarnation=inc, seq=seq)
            self.ack_publishers[cid].put(ack.to_bytes())

    def publish_limiter(self) -> None:
        """Publishes the limiter's state when inserts or samples open or close, and every limiter interval."""
        fields = self.arranger.limiter_fields()
        flags = (fields["insert_open"], fields["sample_open"])
        if flags != self.last_flags or self.limiter_timer.due():
            self.limiter.put(LimiterState(sender=self.runtime.ident, **fields).to_bytes())
            self.last_flags = flags

    def metrics(self) -> dict:
        return {**self.arranger.metrics(), "batch_requests_waiting": len(self.waiting)}


def run(runtime: ServiceRuntime) -> int:
    config, acfg, spec = runtime.config, runtime.config.arranger, runtime.spec
    store = ArrangerStore(runtime.run_dir / "arranger") if runtime.run_dir else None
    try:
        rng = np.random.default_rng(service_seed(config.run.seed, "arranger"))
        arranger = Arranger(spec, config, store, log=runtime.log, rng=rng)
    except ConfigError as exc:  # a replay that does not fit in memory
        runtime.log.error("config error: %s", exc)
        return 2
    try:
        try:
            restored = arranger.restore(spec)
        except (StoreError, ValueError, KeyError) as exc:
            runtime.log.error("cannot restore the arranger from %s: %s (move it away to start empty)",
                              store.dir if store else "-", exc)
            return 2
        if store is not None:
            runtime.log.info("restored %d positions (%d segments re-read from the log) from %s",
                             arranger.replay.num_positions, restored, store.dir)
        if acfg.dataset_in:
            try:
                loaded = arranger.load_dataset(acfg.dataset_in, spec)
            except ValueError as exc:
                runtime.log.error("%s", exc)
                return 2
            runtime.log.info("loaded %d segments (%d positions in the replay) from the dataset %s", loaded,
                             arranger.replay.num_positions, acfg.dataset_in)
        service = ArrangerService(runtime, arranger)
        metrics, snapshots = runtime.every(acfg.metrics_interval_s), runtime.every(acfg.snapshot_interval_s)
        while runtime.running:
            busy = service.serve_batches()
            busy |= service.serve_jobs()
            busy |= service.take_results()
            busy |= service.take_priorities()
            busy |= service.take_segments()
            service.send_acks()
            service.publish_limiter()
            if metrics.due():
                runtime.publish_metrics(service.metrics())
            if store is not None and snapshots.due():
                arranger.snapshot()
            if not busy:
                time.sleep(0.002)
        arranger.snapshot()
        runtime.publish_metrics(arranger.metrics())
        return 0
    finally:
        if store is not None:
            store.close()
        arranger.close()
