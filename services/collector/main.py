"""Collector: steps N environments together, searches their roots in one batch with the newest
weights, and publishes game segments to the arranger."""

from __future__ import annotations

import time
import zlib

import numpy as np
import torch

from zenzero.config import Config, temperature_at
from zenzero.delivery import SegmentSender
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
        sender = SegmentSender(runtime, config.collector.max_unacked_segments, config.collector.resend_after_s)
        builder = SegmentBuilder(runtime.ident, len(envs.envs), config.collector.segment_length,
                                 tail=algo.unroll_steps + algo.td_steps, incarnation=sender.incarnation,
                                 obs_dtype=envs.spec.obs_dtype)
        runtime.log.info("search: %s, %d envs of %s", default_implementation(), len(envs.envs), config.env.id)
        if not runtime.wait_for_member("arranger", "the arranger") or not follower.wait_initial():
            return 0
        runtime.log.info("weights version %d loaded; collecting", model.version)
        env_steps, episodes, recent_returns = 0, 0, []
        last_metrics, pause_logged = time.monotonic(), None
        while runtime.running:
            follower.poll()
            sender.poll()
            if time.monotonic() - last_metrics >= config.collector.metrics_interval_s:
                last_metrics = time.monotonic()
                values = {"env_steps": env_steps, "episodes": episodes, "segments_sent": sender.sent,
                          "segments_resent": sender.resent, "segments_unacked": len(sender.unacked),
                          "positions_sent": sender.positions, "model_version": model.version,
                          "paused": float(sender.paused is not None)}
                if recent_returns:
                    values["train_return_mean"] = float(np.mean(recent_returns))
                runtime.publish_metrics(values)
            reason = sender.paused
            if reason is not None:
                if reason != pause_logged:
                    runtime.log.info("paused: %s", reason)
                    pause_logged = reason
                time.sleep(0.01)
                continue
            pause_logged = None
            obs, legal = envs.obs, envs.legal_masks()
            decision = agent.act(obs, legal, temperature=temperature_at(algo.temperature_schedule, model.learner_step))
            step = envs.step(decision.actions)
            final_values = None
            if step.truncated.any():  # the truncated episodes' last targets bootstrap from these values
                cut = np.flatnonzero(step.truncated)
                final_values = np.zeros(len(envs.envs))
                final_values[cut] = agent.values(step.final_obs[cut], np.ones((len(cut), envs.spec.num_actions), bool))
            for segment in builder.add(obs, legal, decision, step.rewards, step.final_obs, step.terminated,
                                       step.truncated, model.version, final_values):
                sender.send(segment)
            env_steps += len(envs.envs)
            episodes += len(step.returns)
            recent_returns = (recent_returns + step.returns)[-20:]
        envs.close()
        left = sender.flush(timeout_s=5.0)
        if left:
            runtime.log.warning("%d segments were not acknowledged before stopping", left)
        runtime.publish_metrics({"env_steps": env_steps, "episodes": episodes, "segments_sent": sender.sent,
                                 "segments_resent": sender.resent, "segments_unacked": left,
                                 "positions_sent": sender.positions, "model_version": model.version})
        return 0
    finally:
        runtime.close()
