"""Collector: steps N environments together, searches their roots in one batch with the newest
weights, and publishes game segments to the arranger."""

from __future__ import annotations

import time

import numpy as np

from zenzero.acting.exploration import epsilon_at, temperature_at, temperature_schedule
from zenzero.acting.segments import SegmentBuilder, final_values
from zenzero.algorithms import algorithm_of, make_agent
from zenzero.bus.delivery import SegmentSender
from zenzero.bus.runtime import ServiceRuntime
from zenzero.bus.weights import WeightsFollower
from zenzero.config.seeds import service_seed
from zenzero.envs.batch import EnvBatch
from zenzero.models.registry import configure_torch, make_inference_model
from zenzero.search import default_implementation


def run(runtime: ServiceRuntime) -> int:
    configure_torch()
    config, spec, ccfg = runtime.config, runtime.spec, runtime.config.collector
    seed = service_seed(config.run.seed, "collector", runtime.ident)
    envs = EnvBatch.make(config.env, ccfg.num_envs, seed, step_timeout_s=ccfg.env_step_timeout_s)
    try:
        model = make_inference_model(spec.env, config, needs=algorithm_of(config).needs)
        follower = WeightsFollower(runtime, model)
        agent = make_agent(model, config, spec.action, np.random.default_rng(seed))
        sender = SegmentSender(runtime, ccfg.max_unacked_segments, ccfg.resend_after_s)
        builder = SegmentBuilder(runtime.ident, spec, len(envs), ccfg.segment_length,
                                 tail=config.algorithm.unroll_steps + config.algorithm.td_steps,
                                 incarnation=sender.incarnation)
        runtime.log.info("search: %s (%s), %d envs of %s%s", algorithm_of(config).name, default_implementation(),
                         len(envs.envs), config.env.id, f", {envs.slots} agents each" if envs.slots > 1 else "")
        if not runtime.wait_for_member("arranger", "the arranger") or not follower.wait_initial():
            return 0
        runtime.log.info("weights version %d loaded; collecting", model.version)
        counts = {"env_steps": 0, "episodes": 0}
        schedule, exploring = temperature_schedule(config.algorithm), {}
        recent_returns: list[float] = []
        metrics, pause_logged = runtime.every(ccfg.metrics_interval_s), None

        def values() -> dict:
            out = {**counts, "segments_sent": sender.sent, "segments_resent": sender.resent,
                   "segments_unacked": len(sender.unacked), "positions_sent": sender.positions,
                   "segment_bytes_sent": sender.bytes_sent,
                   "model_version": model.version, "paused": float(sender.paused is not None),
                   "env_failures": envs.failed, "env_steps_dropped": builder.dropped_steps, **exploring}
            if recent_returns:
                out["train_return_mean"] = float(np.mean(recent_returns))
            return out

        while runtime.running:
            follower.poll()
            sender.poll()
            if metrics.due():
                runtime.publish_metrics(values())
            reason = sender.paused
            if reason is not None:
                if reason != pause_logged:
                    runtime.log.info("paused: %s", reason)
                    pause_logged = reason
                time.sleep(0.01)
                continue
            pause_logged = None
            rows = envs.active  # every agent of every env: one search
            observed = envs.observe(rows)
            exploring = {"temperature": temperature_at(schedule, model.learner_step),
                         "epsilon": epsilon_at(config.algorithm, counts["env_steps"])}
            decision = agent.act(observed, **exploring)
            step = envs.step(decision.actions, rows)
            for failure in envs.failures:  # an env that raised, returned NaN or hung: reset, its episode dropped
                runtime.log.warning("%s", failure)
            envs.failures.clear()
            for segment in builder.add(observed, decision, step, model.version, final_values(agent, step)):
                sender.send(segment)
            counts["env_steps"] += step.env_steps
            counts["episodes"] += len(step.returns)
            recent_returns = (recent_returns + step.returns)[-20:]
        left = sender.flush(timeout_s=5.0)
        if left:
            runtime.log.warning("%d segments were not acknowledged before stopping", left)
        runtime.publish_metrics(values())
        return 0
    finally:
        envs.close()
