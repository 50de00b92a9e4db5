"""Reanalyzer: a worker that takes observations from the arranger and recomputes their targets with the
newest weights: policies by searching again, bootstrap values with the network; run as many as there are
cores to spare."""

from __future__ import annotations

import time

import numpy as np
import torch

from zenzero import bus as topics
from zenzero.config import Config
from zenzero.envs import env_spec
from zenzero.messages import ReanalyzeJob
from zenzero.model import InferenceModel, MuZeroNet
from zenzero.search import SearchParams
from zenzero.selfplay import SearchAgent, reanalyze
from zenzero.service import ServiceRuntime
from zenzero.weights import WeightsFollower


def run(config: Config, ident: str | None, connect: list[str] | None) -> int:
    torch.set_num_threads(1)
    runtime = ServiceRuntime("reanalyzer", ident, config, connect)
    try:
        spec = env_spec(config.env)
        model = InferenceModel(MuZeroNet(spec, config.algorithm))
        follower = WeightsFollower(runtime, model)
        agent = SearchAgent(model, SearchParams.from_config(config.algorithm), np.random.default_rng(config.run.seed))
        results = runtime.bus.publisher(topics.REANALYZE_RESULT, reliable=True)
        if not follower.wait_initial():
            return 0
        done, last_metrics = 0, time.monotonic()
        while runtime.running:
            follower.poll()
            job = None
            for reply in runtime.bus.get(topics.REANALYZE_JOB, timeout=5.0):
                if reply.ok is not None:
                    job = runtime.receive(reply.ok, ReanalyzeJob, spec)
            if job is not None:
                results.put(reanalyze(agent, job, spec.num_actions, runtime.ident).to_bytes())
                done += 1
            else:
                time.sleep(0.05)
            if time.monotonic() - last_metrics >= 2.0:
                runtime.publish_metrics({"jobs_done": done, "model_version": model.version})
                last_metrics = time.monotonic()
        return 0
    finally:
        runtime.close()
