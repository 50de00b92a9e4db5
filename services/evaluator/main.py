"""Evaluator: plays episodes with the newest weights and no exploration noise, publishes the returns (and
once, on the same episodes, those of the fixed policies of `evaluator.baselines`); keeps the best-scoring
weights as the run directory's `weights_best.pt`."""

from __future__ import annotations

import time

import numpy as np

from zenzero.acting.baselines import make_baseline
from zenzero.acting.evaluation import Ladder, evaluate, evaluation_round, return_metrics
from zenzero.algorithms import algorithm_of, make_agent
from zenzero.bus.runtime import ServiceRuntime
from zenzero.bus.weights import WeightsFollower
from zenzero.config.seeds import service_seed
from zenzero.learning.checkpoint import BestWeights
from zenzero.models.registry import configure_torch, make_inference_model


def _rates(metrics: dict) -> str:
    """Returns ", won W% drew D% lost L%" for rounds against an opponent, else ""."""
    if "eval_win_rate" not in metrics:
        return ""
    elo = f", Elo {metrics['eval_elo']:.0f}" if "eval_elo" in metrics else ""
    return (f", won {metrics['eval_win_rate']:.0%} drew {metrics['eval_draw_rate']:.0%} lost "
            f"{metrics['eval_loss_rate']:.0%}{elo}")


def run(runtime: ServiceRuntime) -> int:
    configure_torch()
    config, ecfg = runtime.config, runtime.config.evaluator
    model = make_inference_model(runtime.spec.env, config, needs=algorithm_of(config).needs)
    follower = WeightsFollower(runtime, model)
    # the same episode seeds (and search seed) every round: returns compare weights, not luck (and a
    # resumed run's first evaluation replays the last one's episodes)
    seed = service_seed(config.run.seed, "evaluator")
    ladder = None
    if ecfg.ladder and runtime.spec.env.num_players == 2:
        ladder = Ladder(config.env, ecfg.ladder, ecfg.ladder_games, seed, num_envs=ecfg.num_envs)
        runtime.log.info("ladder rated from its round robin: %s", ", ".join(
            f"{name} {rating:.0f}" for name, rating in zip(ladder.names, ladder.ratings)))
    if not follower.wait_initial():
        return 0
    baselines = {}
    for name in ecfg.baselines:  # once: their returns do not change
        played = evaluate(config.env, make_baseline(name, runtime.spec.action, config.env.kwargs,
                                                    np.random.default_rng(seed)),
                          ecfg.episodes, seed, should_continue=lambda: runtime.running, num_envs=ecfg.num_envs)
        if played is None:
            return 0
        baselines.update(return_metrics(played, prefix=f"baseline_{name}_"))
        runtime.log.info("baseline %s: mean return %.2f over %d episodes", name, np.mean(played.totals),
                         len(played.totals))
    best = BestWeights(runtime.run_dir, runtime.log) if runtime.run_dir else None
    evaluated_version, rounds = -1, 0
    heartbeat = {"eval_rounds": 0}
    beat = runtime.every(ecfg.metrics_interval_s)

    def publish_heartbeat() -> None:
        """Publishes the latest round's results now and then, also during a long evaluation (for the monitor)."""
        if beat.due():
            runtime.publish_metrics(heartbeat)

    def final_waiting() -> bool:
        """Whether the launcher asked for the final weights' evaluation and they came, newer than the model's."""
        return "evaluate-final" in runtime.requests and follower.newer_waiting()

    def go_on() -> bool:
        """Returns whether to go on with a round (or a wait): not once stopped, nor once the final weights wait."""
        publish_heartbeat()
        return runtime.running and not final_waiting()

    while runtime.running:
        publish_heartbeat()
        follower.poll()
        if model.version == evaluated_version:
            time.sleep(0.1)
            continue
        version, step = model.version, model.learner_step
        started = time.monotonic()
        agent = make_agent(model, config, runtime.spec.action, np.random.default_rng(seed),
                           num_simulations=ecfg.num_simulations or None)
        metrics = evaluation_round(config, agent, runtime.spec.env.num_players, seed, should_continue=go_on,
                                   ladder=ladder)
        if metrics is None:
            if runtime.running:  # the final weights came: they are evaluated now, not after this round
                runtime.log.info("dropped the round of weights v%d for the final weights", version)
                continue
            break
        rounds += 1
        evaluated_version = version
        round_s = time.monotonic() - started
        runtime.log.info("weights v%d (learner step %d): mean return %.2f over %d episodes in %.1f s%s",
                         version, step, metrics["eval_return_mean"], metrics["eval_episodes"], round_s,
                         _rates(metrics))
        if best is not None and best.offer(model.net, version, step, metrics["eval_return_mean"]):
            runtime.log.info("weights v%d saved as %s (the best mean return so far)", version, best.path.name)
        runtime.publish_metrics({**metrics, **baselines, "model_version": version, "learner_step": step,
                                 "eval_rounds": rounds, "eval_round_s": round_s})
        heartbeat = {"eval_rounds": rounds, "last_eval_return_mean": metrics["eval_return_mean"],
                     "last_eval_version": version}
        resume_at = time.monotonic() + ecfg.min_interval_s
        while time.monotonic() < resume_at and go_on() and "evaluate-final" not in runtime.requests:
            time.sleep(0.1)
    return 0
