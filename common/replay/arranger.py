"""The arranger's logic, without the bus: exactly-once storage of segments, the rate limiter, batches,
priorities and durability. `services/arranger` feeds it messages and sends what it returns.

Segments are named by (collector id, incarnation, seq). Each collector incarnation's segments are stored
in seq order: duplicates (seq already accepted) are dropped and counted, early ones wait for the gap to
fill. Accepted segments wait in `pending` while the limiter keeps inserts closed; a stored segment is in
the log before it is acknowledged (see `zenzero.replay.store`).
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from zenzero.bus.messages import (
    Batch,
    MessageError,
    Priorities,
    ReanalyzeJob,
    ReanalyzeResult,
    Segment,
    decode_message,
)
from zenzero.config import Config
from zenzero.replay.rate_limiter import build_limiter
from zenzero.replay.replay import Replay
from zenzero.replay.store import ArrangerStore, read_records, write_record
from zenzero.specs import DataSpec

MAX_EARLY_SEGMENTS = 256  # per collector incarnation, waiting for an earlier seq
JOB_MAX_AGE_S = 30.0


@dataclass(frozen=True)
class _Job:
    """A sampled batch whose positions at `share` are being reanalyzed."""

    batch: Batch
    share: np.ndarray         # [n] int64: the batch rows reanalyzed (its oldest positions)
    policy_mask: np.ndarray   # [n, K+1] bool: unroll steps inside the episode (their obs are the job's obs)
    partial: np.ndarray       # [n, K+1]: the value targets' reward parts (Replay.value_parts)
    discount: np.ndarray      # [n, K+1]: the bootstrap discounts; != 0 where the job's value_obs bootstrap
    created: float


@dataclass
class _Source:
    accepted: int = -1   # highest seq accepted in order (pending or stored)
    stored: int = -1     # highest seq stored durably: what is acknowledged
    early: dict = field(default_factory=dict)  # seq -> (segment, payload) that arrived before a gap filled


class Arranger:
    def __init__(self, spec: DataSpec, config: Config, store: ArrangerStore | None, *, log: logging.Logger,
                 rng: np.random.Generator):
        acfg = config.arranger
        self.config = acfg
        self.log = log
        self.store = store
        self.batch_size = config.learner.batch_size
        self.replay = Replay.of_config(spec, config, rng)
        self.limiter = build_limiter(config)
        self.sources: dict[tuple[str, int], _Source] = {}
        self.pending: deque[tuple[tuple[str, int], int, Segment, bytes]] = deque()
        self.unsynced: set[tuple[str, int]] = set()
        self.counts = {"duplicates": 0, "early_dropped": 0, "batches_served": 0, "priorities_applied": 0,
                       "priorities_ignored": 0, "samples": 0, "reanalyzed_batches": 0, "reanalyze_jobs_expired": 0}
        self.reanalyze_ratio = acfg.reanalyze_ratio
        # with target-network bootstraps the learner recomputes every batch's value targets, so reanalyzers
        # refresh the policies alone (EfficientZero computes reanalyzed values with its target network too)
        self.reanalyze_values = config.algorithm.value_bootstrap == "stored"
        self.jobs: dict[int, _Job] = {}
        self.ready: deque[Batch] = deque()  # reanalyzed batches, in the order they completed
        self.extras: tuple[str, ...] = ()  # what the learner's last request asked batches to carry
        self.next_job_id = 0
        self.next_batch_id = 0
        self.dataset = open(acfg.dataset_out, "ab") if acfg.dataset_out else None

    # segments

    def offer(self, segment: Segment, payload: bytes) -> None:
        """Takes a validated segment: drops it if already accepted, holds it if early, else queues it."""
        key = (segment.collector_id, segment.incarnation)
        source = self.sources.setdefault(key, _Source())
        if segment.seq <= source.accepted or segment.seq in source.early:
            self.counts["duplicates"] += 1
            self.unsynced.add(key)  # acknowledge again: the collector may have missed the ack
            return
        if segment.seq > source.accepted + 1:
            if len(source.early) >= MAX_EARLY_SEGMENTS:
                self.counts["early_dropped"] += 1  # not acknowledged: the collector resends it
                return
            source.early[segment.seq] = (segment, payload)
            return
        self._accept(key, source, segment, payload)
        while source.accepted + 1 in source.early:
            self._accept(key, source, *source.early.pop(source.accepted + 1))

    def _accept(self, key, source: _Source, segment: Segment, payload: bytes) -> None:
        source.accepted = segment.seq
        self.pending.append((key, segment.seq, segment, payload))

    def store_pending(self) -> int:
        """Stores the pending segments the limiter lets in; returns how many it stored."""
        stored = 0
        while self.pending:
            key, seq, segment, payload = self.pending[0]
            if (self.limiter is not None
                    and not self.limiter.can_insert(segment.num_positions, self.replay.num_positions)):
                break
            self.pending.popleft()
            if self.store is not None:
                self.store.append(payload)
            if self.dataset is not None:
                write_record(self.dataset, payload)
            self._insert(key, seq, segment)
            stored += 1
        return stored

    def _insert(self, key, seq: int, segment: Segment) -> None:
        self.replay.insert(segment)
        if self.limiter is not None:
            self.limiter.insert(segment.num_positions)
        self.sources.setdefault(key, _Source()).stored = seq
        self.unsynced.add(key)

    def acks(self) -> list[tuple[str, int, int]]:
        """Makes stored segments durable; returns (collector id, incarnation, seq) acknowledgements due."""
        if not self.unsynced:
            return []
        if self.store is not None:
            self.store.sync()
        if self.dataset is not None:
            self.dataset.flush()
        out = [(cid, inc, self.sources[(cid, inc)].stored) for cid, inc in sorted(self.unsynced)]
        self.unsynced.clear()
        return out

    # batches and priorities

    def can_sample(self, n: int) -> bool:
        if self.replay.num_positions < self.config.min_size:
            return False
        return self.limiter is None or self.limiter.can_sample(n, self.replay.num_positions)

    def sample(self, n: int, sender: str) -> Batch:
        """Draws a batch of n positions with the extras the learner asks for, counted by the limiter (call
        `can_sample` first)."""
        beta0 = self.config.priority_beta
        beta = beta0 + (1.0 - beta0) * min(1.0, self.next_batch_id / self.config.beta_anneal_batches)
        batch = self.replay.sample(n, self.next_batch_id, sender, beta=beta, extras=self.extras)
        self.next_batch_id += 1
        self.counts["samples"] += n
        if self.limiter is not None:
            self.limiter.sample(n)
        return batch

    # reanalyze

    def batch_available(self, n: int) -> bool:
        """Returns whether a batch of n can be served now: a reanalyzed one is ready, or (reanalyze off, or
        `arranger.reanalyze_wait` false) one can be sampled."""
        if self.ready:
            return True
        return (not self.reanalyze_ratio or not self.config.reanalyze_wait) and self.can_sample(n)

    def next_batch(self, n: int, sender: str, extras=()) -> Batch:
        """Returns a reanalyzed batch if one is ready, else a freshly sampled one, with `extras` (call
        batch_available first)."""
        self.counts["batches_served"] += 1
        self.extras = tuple(extras)
        while self.ready and (self.ready[0].actions.shape[0] != n or set(self.ready[0].extras) != set(extras)):
            self.ready.popleft()  # prepared before the learner asked for another size or other extras
        if self.ready:
            self.counts["reanalyzed_batches"] += 1
            return self.ready.popleft()
        return self.sample(n, sender)

    def make_job(self, sender: str, now: float) -> ReanalyzeJob | None:
        """Samples a batch and returns the observations of its oldest reanalyze_ratio share of positions
        (their targets are the stalest; LightZero's choice), whose policies and bootstrap values (with stored
        bootstraps; with target-network ones the learner's target network gives every batch's) a worker should
        recompute, or None when reanalyze is off, enough work is under way, or sampling is closed."""
        for job_id in [j for j, job in self.jobs.items() if now - job.created > JOB_MAX_AGE_S]:
            del self.jobs[job_id]  # its worker died: the batch is lost to reanalyze, not to the learner
            self.counts["reanalyze_jobs_expired"] += 1
        n = int(round(self.reanalyze_ratio * self.batch_size))
        if (n == 0 or len(self.jobs) + len(self.ready) >= self.config.reanalyze_ahead
                or not self.can_sample(self.batch_size)):
            return None
        batch = self.sample(self.batch_size, sender)
        share = np.sort(np.argsort(batch.positions, kind="stable")[:n])  # ids grow with insertion order
        start = batch.positions[share] % self.replay.rows
        mask = batch.policy_weights[share] > 0                                  # [n, K+1]
        rows = (start[:, None] + np.arange(mask.shape[1]))[mask]
        partial, discount, boot = self.replay.value_parts(start)
        if not self.reanalyze_values:
            discount = np.zeros_like(discount)  # no bootstrap for the worker to evaluate
        job_id = self.next_job_id
        self.next_job_id += 1
        self.jobs[job_id] = _Job(batch, share, mask, partial, discount, now)
        return ReanalyzeJob(sender=sender, job_id=job_id, obs=self.replay.obs[rows],
                            legal_masks=self.replay.legal[rows], to_play=self.replay.to_play[rows],
                            value_obs=self.replay.obs[boot[discount != 0]])

    def complete_job(self, result: ReanalyzeResult) -> bool:
        """Puts the fresh policies and value targets into their batch; returns False for an unknown or
        mismatched job."""
        job = self.jobs.pop(result.job_id, None)
        if job is None:
            return False
        bootstraps = job.discount != 0
        if result.policies.shape[0] != int(job.policy_mask.sum()) or result.values.shape[0] != int(bootstraps.sum()):
            return False
        policies = np.array(job.batch.target_policies)
        refreshed = policies[job.share]
        refreshed[job.policy_mask] = result.policies
        policies[job.share] = refreshed
        fields = {"target_policies": policies}
        if result.sampled_actions is not None:
            sampled = np.array(job.batch.sampled_actions)
            rows = sampled[job.share]
            rows[job.policy_mask] = result.sampled_actions
            sampled[job.share] = rows
            fields["sampled_actions"] = sampled
        if self.reanalyze_values:
            fresh = np.zeros(job.discount.shape)
            fresh[bootstraps] = result.values
            values = np.array(job.batch.target_values)
            values[job.share] = job.partial + job.discount * fresh
            fields["target_values"] = values.astype(np.float32)
        self.ready.append(replace(job.batch, **fields))
        return True

    def update_priorities(self, message: Priorities) -> None:
        applied, ignored = self.replay.update_priorities(message.positions, message.priorities)
        self.counts["priorities_applied"] += applied
        self.counts["priorities_ignored"] += ignored

    # state for the bus

    def limiter_fields(self) -> dict:
        """Returns the fields of the `limiter` message. Inserts are open only while no segment waits for the
        limiter: a collector that went on while the head of the queue cannot be stored would collect env
        steps that the replay ratio does not let the learner train on yet."""
        lim = self.limiter
        sample_open = self.can_sample(self.batch_size)
        insert_open = not self.pending and (lim is None or lim.can_insert(1, self.replay.num_positions))
        inserts = lim.inserts if lim else self.replay.inserted_positions
        samples = lim.samples if lim else self.counts["samples"]
        past_min = inserts - self.config.min_size
        return {"inserts": int(inserts), "samples": int(samples), "size": int(self.replay.num_positions),
                "replay_ratio": float(self.config.replay_ratio),
                "ratio": float(samples / past_min) if past_min > 0 else 0.0,
                "insert_open": bool(insert_open),
                "sample_open": bool(sample_open)}

    def metrics(self) -> dict:
        return {"replay_positions": self.replay.num_positions, "inserted_positions": self.replay.inserted_positions,
                "reanalyze_jobs": len(self.jobs), "reanalyzed_ready": len(self.ready),
                "evicted_positions": self.replay.evicted_positions, "pending_segments": len(self.pending),
                "collectors_seen": len(self.sources), **self.counts,
                **{f"stored_seq/{k}": v for k, v in self.stored_seqs().items()},
                **{f"limiter/{k}": float(v) for k, v in self.limiter_fields().items()}}

    def stored_seqs(self) -> dict[str, int]:
        """Returns, per 'collector#incarnation', the highest seq stored."""
        return {f"{cid}#{inc}": s.stored for (cid, inc), s in self.sources.items()}

    # durability

    def snapshot(self) -> None:
        """Writes the replay, the limiter's counts and the collectors' seqs to the store."""
        if self.store is None:
            return
        meta = {"sources": [[cid, inc, s.stored] for (cid, inc), s in self.sources.items()],
                "counts": self.counts, "next_batch_id": self.next_batch_id,
                "limiter": [self.limiter.inserts, self.limiter.samples] if self.limiter else None}
        state = self.replay.state()
        arrays = {k: v for k, v in state.items() if isinstance(v, np.ndarray)}
        meta["replay"] = {k: v for k, v in state.items() if not isinstance(v, np.ndarray)}
        # pending segments are not acknowledged: after a restart the collectors resend them
        self.store.snapshot(arrays, meta)

    def load_dataset(self, path: str, spec: DataSpec) -> int:
        """Inserts the segments of a dataset file that are not stored yet; returns how many it inserted.
        Raises ValueError naming the file and record that is not a valid segment of this environment."""
        try:
            payloads, _ = read_records(Path(path))
        except OSError as exc:
            raise ValueError(f"arranger.dataset_in {path}: cannot read it: {exc.strerror}") from None
        inserted = self._reinsert(payloads, spec, f"arranger.dataset_in {path}")
        self.unsynced.clear()
        return inserted

    def _reinsert(self, payloads: list[bytes], spec: DataSpec, where: str) -> int:
        """Inserts logged or dataset segments not stored yet, in order; returns how many it inserted."""
        inserted = 0
        for i, payload in enumerate(payloads):
            try:
                segment = decode_message(payload, Segment, spec)
            except MessageError as exc:
                raise ValueError(f"{where}: record {i} is not a valid segment: {exc}") from None
            key = (segment.collector_id, segment.incarnation)
            source = self.sources.setdefault(key, _Source())
            if segment.seq <= source.stored:
                continue  # already in the replay
            source.accepted = max(source.accepted, segment.seq)
            self._insert(key, segment.seq, segment)
            inserted += 1
        return inserted

    def close(self) -> None:
        if self.dataset is not None:
            self.dataset.close()
            self.dataset = None

    def restore(self, spec: DataSpec) -> int:
        """Loads the store's snapshot and log; returns the number of segments re-read from the log."""
        if self.store is None:
            return 0
        snapshot, payloads = self.store.load()
        if snapshot is not None:
            self.replay.load_snapshot(snapshot)
            meta = snapshot["meta"]
            for cid, inc, stored in meta["sources"]:
                self.sources[(cid, int(inc))] = _Source(accepted=int(stored), stored=int(stored))
            self.counts.update(meta["counts"])
            self.next_batch_id = int(meta["next_batch_id"])
            if self.limiter is not None and meta["limiter"] is not None:
                self.limiter.inserts, self.limiter.samples = (int(x) for x in meta["limiter"])
        self._reinsert(payloads, spec, f"the arranger's segment log in {self.store.dir}")
        self.unsynced = set(self.sources)  # tell every known collector where it stands
        return len(payloads)
