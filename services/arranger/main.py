"""Arranger: stores the collectors' segments and answers the learner's batch requests."""

from __future__ import annotations

import time

import numpy as np

from zenzero import bus as topics
from zenzero.config import Config
from zenzero.envs import env_spec
from zenzero.messages import BatchRequest, Segment
from zenzero.replay import Replay
from zenzero.service import ServiceRuntime

MAX_SEGMENTS_PER_TURN = 64


def run(config: Config, ident: str | None, connect: list[str] | None) -> int:
    runtime = ServiceRuntime("arranger", ident, config, connect)
    try:
        spec = env_spec(config.env)
        algo = config.algorithm
        replay = Replay(spec, capacity=config.arranger.capacity, discount=algo.discount,
                        unroll_steps=algo.unroll_steps, td_steps=algo.td_steps,
                        rng=np.random.default_rng(config.run.seed + 20_000))
        segments = runtime.bus.subscriber(topics.SEGMENT, "*", capacity=100_000)
        batches = runtime.bus.queryable(topics.BATCH)
        served, refused, next_batch_id = 0, 0, 0
        last_metrics = time.monotonic()
        while runtime.running:
            busy = False
            for _ in range(MAX_SEGMENTS_PER_TURN):
                sample = segments.try_recv()
                if sample is None:
                    break
                busy = True
                segment = runtime.receive(sample, Segment, spec)
                if segment is not None:
                    replay.insert(segment)
            while (query := batches.try_recv()) is not None:
                busy = True
                request = runtime.receive_payload(query.payload.to_bytes() if query.payload else b"", BatchRequest)
                if request is None:
                    query.reply_err(b"malformed batch request")
                elif replay.num_positions < config.arranger.min_size:
                    refused += 1
                    query.reply_err(f"replay holds {replay.num_positions} of the {config.arranger.min_size} "
                                    "positions needed to sample".encode())
                else:
                    batch = replay.sample(request.batch_size, next_batch_id, runtime.ident)
                    next_batch_id += 1
                    query.reply(query.key_expr, batch.to_bytes())
                    served += 1
            if time.monotonic() - last_metrics >= config.arranger.metrics_interval_s:
                last_metrics = time.monotonic()
                runtime.publish_metrics({"replay_positions": replay.num_positions,
                                         "inserted_positions": replay.inserted_positions,
                                         "evicted_positions": replay.evicted_positions,
                                         "batches_served": served, "batches_refused": refused})
            if not busy:
                time.sleep(0.002)
        return 0
    finally:
        runtime.close()
