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

`--regression-episodes N` also fits a plain Q network (no model, no search) to the returns of N random
episodes, compares it with Monte Carlo at the same states (whether the data hold the actions' effect) and
plays its greedy agent on the same 20 episodes.

    python bench/spread_probe.py --steps 2000 [--set algorithm.consistency_loss_weight=2 ...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from zenzero.acting.agent import make_agent
from zenzero.acting.baselines import ScriptedAgent, make_baseline
from zenzero.acting.evaluation import evaluate
from zenzero.acting.segments import SegmentBuilder
from zenzero.bus.messages import DataSpec
from zenzero.config import load_config
from zenzero.envs.batch import EnvBatch
from zenzero.envs.factory import env_spec, make_env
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


def random_returns(config, episodes: int, horizon: int, rng):
    """Returns (observations [N, 18], actions [N], discounted `horizon`-step returns [N]) as tensors, of every
    agent at every step of `episodes` uniformly random episodes that has `horizon` steps left."""
    import torch

    discount = config.algorithm.discount
    inputs, actions, returns = [], [], []
    for episode in range(episodes):
        env = make_env(config.env)
        observations = [{slot: step.obs for slot, step in env.reset(seed=100_000 + episode).items()}]
        joints, rewards = [], []
        while True:
            joint = {slot: np.int64(rng.integers(5)) for slot in observations[-1]}
            out = env.step(joint)
            joints.append(joint)
            rewards.append({slot: step.reward for slot, step in out.acted.items()})
            observations.append({slot: step.obs for slot, step in out.acted.items()})
            if any(step.truncated or step.terminated for step in out.acted.values()):
                break
        for t in range(len(joints) - horizon + 1):
            for slot in joints[t]:
                inputs.append(observations[t][slot])
                actions.append(joints[t][slot])
                returns.append(sum(discount ** k * rewards[t + k][slot] for k in range(horizon)))
    return (torch.tensor(np.array(inputs)), torch.tensor(np.array(actions)),
            torch.tensor(np.array(returns), dtype=torch.float32))


def q_regression(config, episodes: int, horizon: int, steps: int, rng):
    """Returns a plain Q network (observations [N, obs] -> the 5 actions' Q [N, 5], two hidden layers of the
    config's width) fitted by squared error to the discounted `horizon`-step returns of the actions taken in
    `episodes` random episodes: how well a direct regression ranks an agent's actions from the same kind of
    data."""
    import torch

    x, a, y = random_returns(config, episodes, horizon, rng)
    width = config.algorithm.hidden_size
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], width), torch.nn.ReLU(), torch.nn.Linear(width, width),
                              torch.nn.ReLU(), torch.nn.Linear(width, 5))
    optimizer = torch.optim.Adam(net.parameters(), 1e-3)
    generator = torch.Generator().manual_seed(0)
    for _ in range(steps):
        rows = torch.randint(len(x), (config.learner.batch_size,), generator=generator)
        loss = ((net(x[rows]).gather(1, a[rows, None])[:, 0] - y[rows]) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    print(f"Q regression: {len(x)} agent positions of {episodes} random episodes, {steps} steps, last loss "
          f"{loss.item():.3f}")
    return lambda obs: net(torch.tensor(obs)).detach().numpy()  # [N, obs] -> [N, 5]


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
    parser.add_argument("--regression-episodes", type=int, default=0,
                        help="also fit a plain Q network to the --horizon-step returns of this many random episodes "
                             "and compare it with Monte Carlo at the same states (0: not)")
    parser.add_argument("--regression-steps", type=int, default=6000)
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
    regression = (q_regression(config, args.regression_episodes, args.horizon, args.regression_steps,
                               np.random.default_rng(2)) if args.regression_episodes else None)
    rng = np.random.default_rng(1)
    spreads, true_spreads, correlations, reliability, regressed = [], [], [], [], []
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
            if regression is not None:
                regressed.append(np.corrcoef(regression(obs[None])[0], true_q)[0, 1])
    returns = evaluate(config.env, make_agent(model, config, spec.action, np.random.default_rng(0)), 20, 10_000)
    if regression is not None:
        greedy = ScriptedAgent(lambda obs, rng: regression(np.asarray(obs.obs, np.float32)).argmax(axis=1),
                               np.random.default_rng(0))
        print(f"greedy agent of the plain Q regression: mean return "
              f"{np.mean(evaluate(config.env, greedy, 20, 10_000).totals):.1f} over 20 episodes")
    print(f"Q spread over the 5 actions: model {np.mean(spreads):.3f}, Monte Carlo {np.mean(true_spreads):.3f} "
          f"(ratio {np.mean(spreads) / np.mean(true_spreads):.2f}); within-state correlation "
          f"{np.mean(correlations):.2f} (Monte Carlo against itself: {np.mean(reliability):.2f})")
    if regressed:
        print(f"plain Q regression: within-state correlation with Monte Carlo {np.mean(regressed):.2f}")
    print(f"greedy agent of the model: mean return {np.mean(returns.totals):.1f} over 20 episodes")


if __name__ == "__main__":
    main()
