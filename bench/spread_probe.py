"""Does a MuZero model trained on simple_spread rank an agent's actions? (issue 14's open question)

Trains the config's network offline on the replay of uniformly random play (`--episodes` episodes, 8 envs
at a time), then, at states of fresh random episodes, compares the model's one-step Q of each of agent 0's
5 actions (reward + discount * value after the action) with Monte-Carlo Q (the mean discounted return over
`--horizon` steps, the other agents and agent 0 itself random after the first step, `--rollouts` rollouts a
state, the 5 actions' rollouts on common random numbers; a second estimate of the same state measures how
far Monte Carlo agrees with itself), and plays the greedy agent of that model on the evaluator's 20
episodes. Prints the spread of Q over the actions (max - min) of the model against Monte Carlo's as a ratio,
their mean within-state correlation, and the returns (random play scores about -78, the heuristic about
-45).

    python bench/spread_probe.py --steps 2000 [--set algorithm.consistency_loss_weight=2 ...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from zenzero.acting.agent import make_agent
from zenzero.acting.baselines import make_baseline
from zenzero.acting.evaluation import evaluate
from zenzero.acting.segments import SegmentBuilder
from zenzero.bus.messages import DataSpec
from zenzero.config import load_config
from zenzero.envs.adapters import env_spec, make_env
from zenzero.envs.batch import EnvBatch
from zenzero.learning.trainer import Trainer
from zenzero.models.inference import InferenceModel
from zenzero.models.registry import configure_torch
from zenzero.replay.replay import Replay


def random_replay(config, spec: DataSpec, episodes: int) -> Replay:
    algo = config.algorithm
    batch = EnvBatch.make(config.env, 8, seed=0)
    player = make_baseline("random", spec.action, {}, np.random.default_rng(0))
    builder = SegmentBuilder("probe", spec, len(batch), 25, algo.unroll_steps + algo.td_steps)
    replay = Replay.of_config(spec, config, np.random.default_rng(0), prioritized=False, capacity=200_000)
    for _ in range(25 * episodes // 8):
        rows = batch.active
        observed = batch.observe(rows)
        decision = player.act(observed)
        step = batch.step(decision.actions, rows)
        for segment in builder.add(observed, decision, step, 0, np.zeros(len(rows)) if step.truncated.any() else None):
            replay.insert(segment)
    return replay


def monte_carlo_q(config, seed: int, history: list, rollouts: int, horizon: int, rng) -> np.ndarray:
    """Returns agent 0's Q of each action at the state that `history` (joint actions) leads to from `seed`.
    The 5 actions of a rollout share its random numbers (the others' actions and everyone's after the first
    step), so that the differences between actions are not drowned by the rollouts' noise."""
    q = np.zeros(5)
    for _ in range(rollouts):
        others, continuation = rng.integers(5, size=2), int(rng.integers(2**31))
        for action in range(5):
            moves = np.random.default_rng(continuation)
            env = make_env(config.env)
            env.reset(seed=seed)
            for joint in history:
                env.step(joint)
            out = env.step({0: np.int64(action), 1: np.int64(others[0]), 2: np.int64(others[1])})
            total = out.acted[0].reward
            for k in range(1, horizon):
                if any(s.truncated for s in out.acted.values()):
                    break
                out = env.step({slot: np.int64(moves.integers(5)) for slot in out.acted})
                total += config.algorithm.discount ** k * out.acted[0].reward
            q[action] += total / rollouts
    return q


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", default="configs/mpe/simple_spread_muzero.yaml")
    parser.add_argument("--steps", type=int, default=2000, help="learner steps on the random replay")
    parser.add_argument("--episodes", type=int, default=400, help="random episodes in the replay")
    parser.add_argument("--states", type=int, default=20, help="states the Q values are compared at")
    parser.add_argument("--rollouts", type=int, default=24)
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    configure_torch()
    config = load_config(args.config, args.overrides)
    spec = DataSpec.of(env_spec(config.env), config)
    replay = random_replay(config, spec, args.episodes)
    trainer = Trainer(spec, config)
    started = time.monotonic()
    for step in range(1, args.steps + 1):
        metrics, _ = trainer.train_step(replay.sample(config.learner.batch_size, step, "probe", extras=trainer.extras))
    print(f"{args.steps} learner steps in {time.monotonic() - started:.0f} s; last losses "
          + " ".join(f"{k} {v:.3f}" for k, v in metrics.items() if k.endswith("loss")))
    model = InferenceModel(trainer.net)
    rng = np.random.default_rng(1)
    spreads, true_spreads, correlations, reliability = [], [], [], []
    for state in range(args.states):
        seed = 500 + state
        history = [{slot: np.int64(rng.integers(5)) for slot in range(3)} for _ in range(4 + state % 10)]
        env = make_env(config.env)
        env.reset(seed=seed)
        for joint in history:
            obs = env.step(joint).acted[0].obs
        true_q = monte_carlo_q(config, seed, history, args.rollouts, args.horizon, rng)
        again = monte_carlo_q(config, seed, history, args.rollouts, args.horizon, rng)
        if np.ptp(true_q) > 0 and np.ptp(again) > 0:
            reliability.append(np.corrcoef(true_q, again)[0, 1])
        root = model.initial(obs[None].repeat(5, 0))
        after = model.recurrent(root.latent, np.arange(5))
        q = after.reward + config.algorithm.discount * after.value
        spreads.append(np.ptp(q))
        true_spreads.append(np.ptp(true_q))
        if np.ptp(true_q) > 0:  # (an episode cut within the horizon can leave every action the same)
            correlations.append(np.corrcoef(q, true_q)[0, 1])
    returns = evaluate(config.env, make_agent(model, config, spec.action, np.random.default_rng(0)), 20, 10_000)
    print(f"Q spread over the 5 actions: model {np.mean(spreads):.3f}, Monte Carlo {np.mean(true_spreads):.3f} "
          f"(ratio {np.mean(spreads) / np.mean(true_spreads):.2f}); within-state correlation "
          f"{np.mean(correlations):.2f} (Monte Carlo against itself: {np.mean(reliability):.2f})")
    print(f"greedy agent of the model: mean return {np.mean(returns.totals):.1f} over 20 episodes")


if __name__ == "__main__":
    main()
