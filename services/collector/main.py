"""Collector: steps N environments together, searches their roots in one batch with the newest
weights, and publishes game segments to the arranger."""

from __future__ import annotations

import time
import zlib

import numpy as np
import torch

from zenzero import bus as topics
from zenzero.config import Config, temperature_at
from zenzero.envs import EnvBatch
from zenzero.model import InferenceModel, MuZeroNet
from zenzero.search import SearchParams, default_implementation
from zenzero.selfplay import SearchAgent, SegmentBuilder
from zenzero.service import ServiceRuntime
from zenzero.weights import WeightsFollower


def run(config: Config, ident: str | None, connect: list[str] | None) -> int:
    torch.set_num_threads(1)
    runtime = ServiceRuntime("collector", ident, config, connect)
    try:
        seed = config.run.seed + zlib.crc32(runtime.ident.encode()) % 100_000
        envs = EnvBatch(config.env, config.collector.num_envs, seed)
        algo = config.algorithm
        model = InferenceModel(MuZeroNet(envs.spec, algo))
        follower = WeightsFollower(runtime, model)
        agent = SearchAgent(model, SearchParams.from_config(algo), np.random.default_rng(seed))
        builder = SegmentBuilder(runtime.ident, len(envs.envs), config.collector.segment_length,
                                 tail=algo.unroll_steps + algo.td_steps)
        segments = runtime.bus.publisher(topics.SEGMENT, runtime.ident, reliable=True)
        runtime.log.info("search: %s, %d envs of %s", default_implementation(), len(envs.envs), config.env.id)
        if not runtime.wait_for_member("arranger", "the arranger") or not follower.wait_initial():
            return 0
        runtime.log.info("weights version %d loaded; collecting", model.version)
        env_steps, episodes, recent_returns, sent = 0, 0, [], 0
        last_metrics = time.monotonic()
        while runtime.running:
            follower.poll()
            obs, legal = envs.obs, envs.legal_masks()
            decision = agent.act(obs, legal, temperature=temperature_at(algo.temperature_schedule, model.learner_step))
            step = envs.step(decision.actions)
            for segment in builder.add(obs, legal, decision, step.rewards, step.final_obs, step.terminated,
                                       step.truncated, model.version):
                segments.put(segment.to_bytes())
                sent += 1
            env_steps += len(envs.envs)
            episodes += len(step.returns)
            recent_returns = (recent_returns + step.returns)[-20:]
            if time.monotonic() - last_metrics >= config.collector.metrics_interval_s:
                last_metrics = time.monotonic()
                values = {"env_steps": env_steps, "episodes": episodes, "segments_sent": sent,
                          "model_version": model.version}
                if recent_returns:
                    values["train_return_mean"] = float(np.mean(recent_returns))
                runtime.publish_metrics(values)
        envs.close()
        return 0
    finally:
        runtime.close()
