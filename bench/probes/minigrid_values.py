"""What a MiniGrid-Empty network believes: its value of every cell and heading, and its reward for stepping
onto the goal; optionally, what a network trained offline on the same run's replay comes to believe.

    python bench/probes/minigrid_values.py RUN_DIR [--trace STEPS] [--imagine STEPS] [--retrain STEPS [--prioritized]
        [--resume]] [--set KEY=VALUE ...]

Reads RUN_DIR/weights_final.pt with the run's config.yaml and prints, per heading (right, down, left, up),
the grid of the representation's values (rows y, columns x; the goal at the bottom right), the network's
reward for `forward` from the two cells beside the goal facing it, the spread of each grid, its mean reward
for the moves that pay nothing, and at three states the value its dynamics predicts after each move against
its value of the real next observation. A network that has learned the task shows values rising along the
path to the goal, a goal reward near the mean of the rewards paid there (MiniGrid pays 1 - 0.9 * steps /
max_steps, and the step count is not in the observation), a reward near 0 for every other move, and
dynamics whose values differ by move as the real next observations' do; issue 13's failed runs show value
maps flat to within a few hundredths, a goal reward near 0 and dynamics that ignore the move.

`--trace STEPS` then plays the evaluator's first episode (its seed, no noise, the most visited action) for
up to STEPS steps and prints each step: the agent's cell and heading, the action played, the network's prior,
the search's visits and Q of each action; a state seen before is marked, so a greedy agent that loops (the
evaluator's 0) shows where, and whether the prior or the Q values chose the looping action. With `--by-q` it
plays the visited action of highest Q instead (MCTS's "max child"), to see whether the search knew better than
its visit counts.

`--imagine STEPS` then prints what the model promises from the start: the search's Q there after 50 to 400
simulations, and the imagined path that takes the action of highest reward + discount x value for STEPS
steps. Empty-8x8 pays at most 0.967 in an episode, so anything above is a return the world cannot give (a
reward pump: a latent the dynamics return to, where the reward head pays every step).

`--retrain STEPS` then trains a network (a fresh one, or the run's last learner state with `--resume`) on
the run's replay as the arranger saved it (RUN_DIR/arranger/snapshot.npz), sampling uniformly or, with
`--prioritized`, as the run's arranger did (priority^alpha, importance weights at beta 0.4, priorities
updated from each step), and prints the goal's reward and the values beside it every STEPS/6 steps: the
same data, the same learner, the sampling alone changed (bench/RESULTS.md, "Exploration on MiniGrid").
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from zenzero.tools.eval import load_for_eval

HEADINGS = ("right", "down", "left", "up")
FORWARD = 2  # MiniGrid's action 2
BETA = 0.4  # the arranger's importance-weight exponent at the start (arranger.priority_beta)


class Grid:
    """Places the agent anywhere in the env's (fixed) layout and returns its observation there."""

    def __init__(self, config):
        from zenzero.envs.factory import make_env

        if not config.env.id.startswith("MiniGrid-Empty"):
            raise SystemExit(f"{config.env.id}: this probe reads MiniGrid-Empty layouts only")
        self.env = make_env(config.env, training=False)
        self.env.reset(seed=0)
        self.world = self.env.env.unwrapped
        self.inner = self.world.width - 2
        self.goal = (self.inner, self.inner)

    def obs(self, x: int, y: int, heading: int) -> np.ndarray:
        self.world.agent_pos, self.world.agent_dir = np.array([x, y]), heading
        return self.env._obs(self.world.gen_obs())[None]

    def beside_goal(self):
        """The two (x, y, heading) from which `forward` enters the goal."""
        return (self.goal[0] - 1, self.goal[1], 0), (self.goal[0], self.goal[1] - 1, 1)


def goal_reward(model, grid: Grid) -> list[float]:
    out = []
    for x, y, heading in grid.beside_goal():
        root = model.initial(grid.obs(x, y, heading))
        out.append(float(model.recurrent(root.latent, np.array([FORWARD])).reward[0]))
    return out


def print_dynamics(model, grid: Grid) -> None:
    """Per probe state: the value the dynamics predicts after each of the three moves, against the
    representation's value of the observation the move really leads to. A model that ignores the action
    predicts the same value after every move, and no search can then tell the moves apart."""
    for x, y, heading in ((1, 1, 0), (grid.inner, 1, 0), (grid.inner, 2, 1)):
        root = model.initial(grid.obs(x, y, heading))
        after = model.recurrent(np.repeat(root.latent, 3, 0), np.arange(3))
        real = []
        for action in range(3):
            grid.obs(x, y, heading)
            real.append(model.initial(grid.env.step(np.int64(action)).obs[None]).value[0])
        print(f"({x}, {y}) facing {HEADINGS[heading]}: value after left/right/forward, dynamics "
              + " ".join(f"{v:.3f}" for v in after.value) + " | real next observation "
              + " ".join(f"{v:.3f}" for v in real))


def print_map(model, grid: Grid) -> None:
    spread = []
    for heading, name in enumerate(HEADINGS):
        values = np.full((grid.inner, grid.inner), np.nan)
        for x in range(1, grid.inner + 1):
            for y in range(1, grid.inner + 1):
                if (x, y) != grid.goal:
                    values[y - 1, x - 1] = model.initial(grid.obs(x, y, heading)).value[0]
        spread.append(np.nanmax(values) - np.nanmin(values))
        print(f"value facing {name}:")
        print(np.array2string(values, precision=2, suppress_small=True))
    for (x, y, heading), reward in zip(grid.beside_goal(), goal_reward(model, grid)):
        print(f"reward for forward onto the goal from ({x}, {y}) facing {HEADINGS[heading]}: {reward:.3f}")
    print(f"value spread (max - min over the cells) per heading: {', '.join(f'{s:.2f}' for s in spread)}")
    print(f"reward for the moves that pay nothing (left, right, forward everywhere but onto the goal): "
          f"mean {unpaid_reward(model, grid):.4f}")


def unpaid_reward(model, grid: Grid) -> float:
    """The mean reward the network predicts for turning or moving anywhere but onto the goal, moves that
    pay 0: a bias the search adds up along every imagined path (MiniGrid's world pays only at the goal)."""
    states = [(x, y, heading) for x in range(1, grid.inner + 1) for y in range(1, grid.inner + 1)
              for heading in range(4) if (x, y) != grid.goal]
    root = model.initial(np.concatenate([grid.obs(*state) for state in states]))
    moves = np.tile(np.arange(3), len(states))  # left, right, forward from every state
    rewards = model.recurrent(np.repeat(root.latent, 3, 0), moves).reward.reshape(len(states), 3)
    paid = np.zeros_like(rewards, bool)
    paid[[states.index(state) for state in grid.beside_goal()], FORWARD] = True
    return float(rewards[~paid].mean())


def trace(model, config, grid: Grid, steps: int, by_q: bool = False) -> None:
    from zenzero.envs.batch import Observations
    from zenzero.search import SearchParams, muzero_search
    from zenzero.specs import ONE_PLAYER
    from zenzero.tools.eval import evaluation_agent

    search = config.algorithm.search
    if search not in ("muzero", "gumbel"):
        raise SystemExit(f"--trace: reads the muzero and gumbel searches, not algorithm.search {search!r}")
    seed = config.run.seed + 10_000  # the evaluator's first episode
    agent, simulations = evaluation_agent(config, grid.env.spec, model, seed)
    params = SearchParams.from_config(config.algorithm, simulations)
    names = [a.name for a in grid.world.actions]
    step = grid.env.reset(seed=seed)
    one_player = np.full(1, ONE_PLAYER, np.int8)
    rule = "the visited action of highest Q" if by_q else "the most visited action"
    print(f"\ngreedy episode (seed {seed}, {simulations} simulations, {rule}); prior / visits / Q per action "
          f"({', '.join(names)}):")
    seen: set[tuple[int, int, int]] = set()
    for t in range(steps):
        state = (int(grid.world.agent_pos[0]), int(grid.world.agent_pos[1]), int(grid.world.agent_dir))
        obs = Observations(step.obs[None], np.asarray(step.legal, bool)[None], one_player)
        # the evaluator's search again (no noise, so the same tree) for its visits and Q, which a Decision leaves out
        root = model.initial(obs.obs)
        gumbel = np.zeros(obs.legal.shape, np.float32) if search == "gumbel" else None
        result = muzero_search(root, obs.legal, model.recurrent, params, gumbel=gumbel, to_play=one_player)
        if by_q:  # the visited action of highest Q instead (MCTS's "max child")
            action = int(np.where(result.visit_counts[0] > 0, result.q_values[0], -np.inf).argmax())
        else:
            action = int(agent.act(obs, temperature=None).actions[0])  # as the evaluator plays
        prior = np.exp(root.policy_logits[0] - root.policy_logits[0].max())
        prior /= prior.sum()
        print(f"{t:3d} ({state[0]}, {state[1]}) {HEADINGS[state[2]]:>5} -> {names[action]:<7} prior "
              + " ".join(f"{p:.2f}" for p in prior) + " | visits " + " ".join(f"{v:2d}" for v in result.visit_counts[0])
              + " | Q " + " ".join(f"{v:.3f}" for v in result.q_values[0]) + (" (seen)" if state in seen else ""))
        seen.add(state)
        step = grid.env.step(np.int64(action))
        if step.terminated or step.truncated:
            print(f"episode over after {t + 1} steps, reward {step.reward:.3f}")
            return


def imagine(model, config, grid: Grid, steps: int) -> None:
    """Prints what the model promises from the start cell (1, 1) facing right: the root's Q after 50 to 400
    simulations of the run's search (no noise), and the path that picks, one step at a time, the action of
    highest predicted reward + discount x value, with each step's reward and value and the discounted sum.
    Empty-8x8 pays at most 0.967 in all (once, at the goal, which ends the episode), so a Q or an imagined
    return above that is the model promising what the world cannot give."""
    from zenzero.search import SearchParams, muzero_search
    from zenzero.specs import ONE_PLAYER

    root = model.initial(grid.obs(1, 1, 0))
    names = [a.name for a in grid.world.actions]
    width = len(names)
    legal, one_player = np.ones((1, width), bool), np.full(1, ONE_PLAYER, np.int8)
    print("\nfrom (1, 1) facing right, the search's most visited action by simulations:")
    for simulations in (50, 100, 200, 400):
        params = SearchParams.from_config(config.algorithm, simulations)
        result = muzero_search(root, legal, model.recurrent, params, to_play=one_player)
        best = int(result.visit_counts[0].argmax())
        print(f"  {simulations:3d}: {names[best]} (visits {result.visit_counts[0][best]}, "
              f"Q {result.q_values[0][best]:.3f}), root value {result.root_values[0]:.3f}")
    discount, latent, total, scale = config.algorithm.discount, root.latent, 0.0, 1.0
    print(f"the model's one-step greedy path from there ({steps} steps):")
    for depth in range(1, steps + 1):
        out = model.recurrent(np.repeat(latent, width, 0), np.arange(width))
        action = int((np.asarray(out.reward) + discount * np.asarray(out.value)).argmax())
        total += scale * float(out.reward[action])
        scale *= discount
        latent = out.latent[action:action + 1]
        if depth <= 12 or depth % 10 == 0:
            print(f"  {depth:3d} {names[action]:<7} reward {float(out.reward[action]):.4f} value "
                  f"{float(out.value[action]):.3f} discounted rewards so far {total:.3f}")


def retrain(run: Path, config, grid: Grid, steps: int, prioritized: bool, resume: bool) -> None:
    from zenzero.algorithms import data_spec, make_trainer
    from zenzero.envs.factory import env_spec
    from zenzero.learning.checkpoint import read_checkpoint
    from zenzero.models.inference import InferenceModel
    from zenzero.replay.replay import Replay
    from zenzero.replay.store import read_snapshot

    spec = data_spec(env_spec(config.env), config)
    replay = Replay.of_config(spec, config, np.random.default_rng(0), prioritized=prioritized)
    replay.load_snapshot(read_snapshot(run / "arranger" / "snapshot.npz"))
    trainer = make_trainer(spec, config)
    if resume:
        trainer.load_state(read_checkpoint(run / "learner" / "checkpoint.pt"))
    print(f"\nretraining {'the run learner' if resume else 'a fresh network'} on its replay "
          f"({replay.num_positions:,} positions), {'prioritized' if prioritized else 'uniform'} sampling")
    started = time.monotonic()
    for step in range(1, steps + 1):
        batch = replay.sample(config.learner.batch_size, step, "probe", beta=BETA, extras=trainer.extras)
        _, priorities = trainer.train_step(batch)
        replay.update_priorities(batch.positions, priorities)
        if step % max(1, steps // 6) == 0 or step == steps:
            model = InferenceModel(trainer.net)
            beside = [model.initial(grid.obs(x, y, h)).value[0] for x, y, h in grid.beside_goal()]
            print(f"step {step:5d} ({time.monotonic() - started:4.0f} s): goal reward "
                  + " ".join(f"{r:.3f}" for r in goal_reward(model, grid))
                  + ", value beside the goal " + " ".join(f"{v:.3f}" for v in beside), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path, help="a run directory (weights_final.pt, config.yaml, arranger/)")
    parser.add_argument("--trace", type=int, default=0, metavar="STEPS", help="play the greedy episode, step by step")
    parser.add_argument("--by-q", action="store_true", help="--trace plays the visited action of highest Q")
    parser.add_argument("--imagine", type=int, default=0, metavar="STEPS",
                        help="the search's Q at the start by simulations, and the model's greedy imagined path")
    parser.add_argument("--retrain", type=int, default=0, metavar="STEPS")
    parser.add_argument("--prioritized", action="store_true", help="retrain with the arranger's sampling")
    parser.add_argument("--resume", action="store_true", help="retrain the run's learner, not a fresh network")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="applied to the run's config (e.g. --retrain with learner.priority_reward_weight=1)")
    args = parser.parse_args()
    from zenzero.models.registry import configure_torch

    configure_torch()
    _, config, _, model = load_for_eval(args.run / "weights_final.pt", None, args.overrides)
    grid = Grid(config)
    print(f"{args.run}: {config.env.id}, discount {config.algorithm.discount}, learner step {model.learner_step}")
    print_map(model, grid)
    print_dynamics(model, grid)
    if args.trace:
        trace(model, config, grid, args.trace, args.by_q)
    if args.imagine:
        imagine(model, config, grid, args.imagine)
    if args.retrain:
        retrain(args.run, config, grid, args.retrain, args.prioritized, args.resume)


if __name__ == "__main__":
    main()
