"""Reanalyzer: a worker that takes observations from the arranger and recomputes their targets with the
newest weights: policies by searching again, bootstrap values with the network; run as many as there are
cores to spare."""

from __future__ import annotations

import time

import numpy as np

from zenzero.acting.reanalyze import reanalyze
from zenzero.algorithms import algorithm_of, make_agent
from zenzero.bus import topics
from zenzero.bus.messages import ReanalyzeJob
from zenzero.bus.runtime import ServiceRuntime
from zenzero.bus.weights import WeightsFollower
from zenzero.config.seeds import service_seed
from zenzero.models.registry import configure_torch, make_inference_model


def run(runtime: ServiceRuntime) -> int:
    configure_torch()
    config, spec = runtime.config, runtime.spec
    model = make_inference_model(spec.env, config, needs=algorithm_of(config).needs)
    follower = WeightsFollower(runtime, model)
    rng = np.random.default_rng(service_seed(config.run.seed, "reanalyzer", runtime.ident))
    agent = make_agent(model, config, spec.action, rng)
    results = runtime.bus.publisher(topics.REANALYZE_RESULT, reliable=True)
    if not follower.wait_initial():
        return 0
    done, metrics = 0, runtime.every(config.arranger.reanalyzer_metrics_interval_s)
    while runtime.running:
        follower.poll()
        job = None
        for reply in runtime.bus.get(topics.REANALYZE_JOB, timeout=5.0):
            if reply.ok is not None:
                job = runtime.receive(reply.ok, ReanalyzeJob, spec)
        if job is not None:
            result = reanalyze(agent, job, spec, runtime.ident, root_noise=config.arranger.reanalyze_root_noise)
            results.put(result.to_bytes())
            done += 1
        else:
            time.sleep(0.05)
        if metrics.due():
            runtime.publish_metrics({"jobs_done": done, "model_version": model.version})
    runtime.publish_metrics({"jobs_done": done, "model_version": model.version})
    return 0
