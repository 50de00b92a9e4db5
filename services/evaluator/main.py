"""Evaluator: plays episodes with the newest weights and no exploration noise, publishes the returns."""

from __future__ import annotations

import time

import numpy as np
import torch

from zenzero.config import Config
from zenzero.envs import env_spec
from zenzero.evaluation import evaluate
from zenzero.model import InferenceModel, MuZeroNet
from zenzero.search import SearchParams
from zenzero.service import ServiceRuntime
from zenzero.weights import WeightsFollower


def run(config: Config, ident: str | None, connect: list[str] | None) -> int:
    torch.set_num_threads(1)
    runtime = ServiceRuntime("evaluator", ident, config, connect)
    try:
        model = InferenceModel(MuZeroNet(env_spec(config.env), config.algorithm))
        follower = WeightsFollower(runtime, model)
        params = SearchParams.from_config(config.algorithm, config.evaluator.num_simulations or None)
        if not follower.wait_initial():
            return 0
        # the same episode seeds every round: returns compare weights, not luck (and a resumed run's first
        # evaluation replays the last one's episodes)
        evaluated_version, rounds, seed = -1, 0, config.run.seed + 10_000
        heartbeat = {"eval_rounds": 0}
        last_beat = time.monotonic()

        def go_on() -> bool:
            """Publishes the latest round's results now and then, also during a long evaluation (for the
            monitor); returns whether to go on."""
            nonlocal last_beat
            if time.monotonic() - last_beat >= config.evaluator.metrics_interval_s:
                runtime.publish_metrics(heartbeat)
                last_beat = time.monotonic()
            return runtime.running

        while go_on():
            follower.poll()
            if model.version == evaluated_version:
                time.sleep(0.1)
                continue
            version, step = model.version, model.learner_step
            started = time.monotonic()
            returns = evaluate(config.env, model, params, config.evaluator.episodes, seed, should_continue=go_on)
            if returns is None:
                break
            rounds += 1
            evaluated_version = version
            runtime.log.info("weights v%d (learner step %d): mean return %.1f over %d episodes in %.1f s",
                             version, step, float(np.mean(returns)), len(returns), time.monotonic() - started)
            runtime.publish_metrics({"eval_return_mean": float(np.mean(returns)),
                                     "eval_return_std": float(np.std(returns)),
                                     "eval_episodes": len(returns), "model_version": version,
                                     "learner_step": step, "eval_rounds": rounds})
            heartbeat = {"eval_rounds": rounds, "last_eval_return_mean": float(np.mean(returns)),
                         "last_eval_version": version}
            if config.evaluator.min_interval_s:
                time.sleep(config.evaluator.min_interval_s)
        return 0
    finally:
        runtime.close()
