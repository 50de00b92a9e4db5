"""The learning tier: per algorithm family, a short run of the real services (arranger, learner, collector)
as threads of this process on a toy task made for it (`zenzero.testing.toys`; Nim for AlphaZero), then the
evaluator's own evaluation of the final weights on fresh episodes, against a goal that the same network
untrained does not reach (each test checks that too) and that a broken family does not either (the
mutations that were run against it are listed in each test's docstring).

Every run trains for a fixed number of learner steps at a fixed replay ratio, so that what it learns hangs
on the data and the steps, not on how fast the machine is; the wall limit only guards against a hang.
What every run shares, and why:
- small MLPs whose heads start at zero (`zero_init_heads`): an untrained agent then sees a uniform policy
  and zero values, so it plays the same action whatever the cue, and scores what a fixed action scores;
- Adam without weight decay: with the heads at zero, the trunk gets no gradient at first, and the decay
  alone (Adam normalises it to a full step) shrank it towards zero before the heads could learn;
- a learning rate of 0.01, batches of 64, 32 positions sampled per env step, and weights published every 10
  steps: each toy needs a few hundred learner steps;
- unscaled latents (`latent_scale: none`) and the value loss at weight 1: the toys' values hang on one
  feature of the observation, which min-max scaling and a small value weight both slowed down.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from zenzero.acting.evaluation import evaluation_round, match_metrics, play_match
from zenzero.algorithms import algorithm_of, make_agent
from zenzero.config import Config, load_config
from zenzero.config.seeds import service_seed
from zenzero.envs.factory import env_spec
from zenzero.games.opponents import PerfectPlayer
from zenzero.local import LocalRun
from zenzero.models.inference import InferenceModel
from zenzero.models.registry import make_model
from zenzero.tools.eval import load_checkpoint, model_of

TIER = ["algorithm.network=mlp", "algorithm.hidden_size=32", "algorithm.latent_size=16", "algorithm.latent_scale=none",
        "algorithm.zero_init_heads=true", "algorithm.value_loss_weight=1", "algorithm.value_support_size=5",
        "algorithm.reward_support_size=5", "algorithm.temperature_schedule=[[0,1.0]]", "algorithm.discount=0.97",
        "learner.learning_rate=0.01", "learner.weight_decay=0", "learner.batch_size=64", "learner.publish_interval=10",
        "arranger.replay_ratio=32", "arranger.min_size=64", "collector.num_envs=8", "collector.segment_length=16",
        "collector.metrics_interval_s=0.5", "arranger.metrics_interval_s=0.5", "learner.metrics_interval_s=0.5",
        "learner.checkpoint_interval=1000000", "bus.connect_timeout_s=20", "run.goal_return=null"]
WALL_S = 150.0  # a guard against a hang: each run takes a fraction of it
SEED = 0


def tier_config(overrides: list[str]) -> Config:
    return load_config(None, [*TIER, f"run.seed={SEED}", *overrides,
                              f"run.name=tier-{os.getpid()}-{time.monotonic_ns() % 10**6}"])


def train(config: Config, steps: int, run_dir: Path) -> InferenceModel:
    """Runs the arranger, learner and a collector in this process until the learner has made `steps` steps;
    returns the learner's final weights as an inference model."""
    with LocalRun(config, services=("arranger", "learner", "collector"), run_dir=run_dir) as run:
        reached = run.wait(lambda m: m.get("learner", {}).get("learner_step", 0) >= steps, timeout=WALL_S)
        # the collector stops first, while the learner still samples, so that the arranger stores (and
        # acknowledges) what the collector sent instead of the collector waiting for acknowledgements
        run.runtimes["collector"].stop("the tier's budget is spent")
        run.threads["collector"].join(timeout=30)
    assert run.errors == {}, run.errors
    assert reached, f"the learner made {run.metrics.get('learner', {}).get('learner_step', 0)} of {steps} steps " \
                    f"in {WALL_S:.0f} s"
    path = run_dir / "weights_final.pt"
    return model_of(load_checkpoint(path), path, config, env_spec(config.env))


def untrained(config: Config) -> InferenceModel:
    """Returns the network the run's learner starts from (its seed stream's), untrained."""
    return InferenceModel(make_model(env_spec(config.env), config, needs=algorithm_of(config).needs,
                                     seed=service_seed(config.run.seed, "learner")))


def eval_return(config: Config, model: InferenceModel) -> float:
    """Returns the mean return of one of the evaluator's rounds (`evaluator.episodes` episodes played by its
    agent) with the model, on fresh episodes: seeds that the run's collector does not play."""
    spec = env_spec(config.env)
    seed = service_seed(config.run.seed, "offline_eval")
    agent = make_agent(model, config, spec.action, np.random.default_rng(seed))
    return evaluation_round(config, agent, spec.num_players, seed)["eval_return_mean"]


def wins_moving_first(config: Config, model: InferenceModel, games: int) -> float:
    """Returns the share of `games` games that the evaluator's agent wins against the perfect player when it
    moves first (of `play_match`'s 2 * games, half moving first, from fresh seeds)."""
    spec = env_spec(config.env)
    seed = service_seed(config.run.seed, "offline_eval")
    agent = make_agent(model, config, spec.action, np.random.default_rng(seed))
    metrics = match_metrics(play_match(config.env, agent, PerfectPlayer(), 2 * games, seed))
    assert metrics["eval_episodes"] == 2 * games
    return metrics["eval_first_win_rate"]


def scores(config: Config, steps: int, run_dir: Path, measure=eval_return) -> tuple[float, float]:
    """Returns the score of the network untrained and after `steps` learner steps of a run."""
    return measure(config, untrained(config)), measure(config, train(config, steps, run_dir))


# DelayedCue with its defaults: 4 doors, the right one (the cue's) pays 1 at the fourth and last step
DELAYED = ["env.id=zenzero.testing.toys:DelayedCue", "algorithm.unroll_steps=2", "algorithm.td_steps=4",
           "evaluator.episodes=40", "evaluator.num_envs=40"]


def test_muzero_finds_the_door_whose_reward_comes_three_steps_later(tmp_path):
    """MuZero with pUCT: the value of the door is carried back from the last step by the n-step value targets
    and the dynamics. An untrained network opens one door whatever the cue: 1/4 on average (0.2-0.225 on
    these 40 episodes for seeds 0-2). Mutation run against it: the value targets' sign flipped (0.0)."""
    config = tier_config([*DELAYED, "algorithm.search=muzero", "algorithm.num_simulations=16"])
    before, after = scores(config, 500, tmp_path)
    assert before < 0.9 <= after, (before, after)


def test_gumbel_muzero_learns_the_door_with_two_simulations(tmp_path):
    """Gumbel MuZero at 2 simulations among 6 doors: each search looks at 2 of them, so only the improved
    policy target (and the policy it trains) can bring the right door among those the next searches look at;
    in evaluation (no Gumbel noise) the 2 looked at are the policy's first two. Untrained: one door, 1/6 on
    average (0.175 here). Mutations: the prior as the policy target instead of the improved policy (0.25), the
    value targets' sign flipped (0.0)."""
    config = tier_config([*DELAYED, "env.kwargs.doors=6", "algorithm.search=gumbel", "algorithm.num_simulations=2"])
    before, after = scores(config, 1200, tmp_path)
    assert before < 0.9 <= after, (before, after)


def test_efficientzero_sums_rewards_across_value_prefix_resets(tmp_path):
    """EfficientZero: value prefix reset every 2 steps, consistency loss on. Of 3 doors the right one pays
    0.75 at each of the first two steps (1.5 in all); the others cost 1 at once and pay 1 at steps 3 and 4
    (1 in all). A search that reads its paths' value prefixes without their reset points (each child's
    reward its prefix less its parent's, also below a reset) loses every reward before a path's last reset:
    the right door's 1.5 vanishes below depth 2, the wrong doors' cost too, and their later 2 looks better.
    The search is deep (24 simulations; after the door only waiting is legal, so its policy runs one
    path). Untrained: one door, (1.5 + 2) / 3 = 1.17 on average (1.125-1.137 here). Mutations: the trees
    never reset the prefix (1.0: the wrong doors); the value targets' sign flipped fails it only at times
    (1.325 in one run of three). Not caught: the LSTM's memory not reset in the search, with or without the trees' reset
    points, or in the unroll. A search whose LSTM runs on past the horizon is right as far as the LSTM's
    sums carry on past it, which they did here; what the reset guards against is an LSTM that does not."""
    config = tier_config(["env.id=zenzero.testing.toys:DelayedCue", "env.kwargs.doors=3",
                          "env.kwargs.right=[0.75,0.75,0,0,0]", "env.kwargs.wrong=[-1,0,1,1,0]",
                          "algorithm.search=muzero", "algorithm.value_prefix_horizon=2",
                          "algorithm.lstm_hidden_size=32", "algorithm.consistency_loss_weight=2",
                          "algorithm.projection_size=32",
                          "algorithm.num_simulations=24", "algorithm.unroll_steps=4", "algorithm.td_steps=3",
                          "collector.segment_length=24", "arranger.capacity=1000", "evaluator.episodes=40",
                          "evaluator.num_envs=40"])
    before, after = scores(config, 500, tmp_path)
    assert before < 1.45 <= after, (before, after)


def test_sampled_muzero_moves_its_gaussian_onto_the_target(tmp_path):
    """Sampled MuZero with a tanh-squashed Gaussian policy over one continuous action: the reward is
    1 - |a - x| for a target x in [-0.75, 0.75] that the observation shows. The search weighs only K = 4
    actions sampled from the policy, so the best of 4 draws of a wide policy scores about 0.75 (0.73-0.74
    with the policy loss off): 0.85 needs the Gaussian trained onto x by the search's visit shares (0.96-0.98
    here). A small replay (150 positions) keeps those targets fresh. Untrained: 0.36-0.46. Mutation: the
    Gaussian's log-probability with its sign flipped (0.009 and 0.04: the policy runs off to the bounds)."""
    config = tier_config(["env.id=zenzero.testing.toys:PointAt", "algorithm.search=sampled",
                          "algorithm.num_sampled_actions=4", "algorithm.num_simulations=16", "algorithm.unroll_steps=1",
                          "algorithm.td_steps=1", "arranger.capacity=150", "evaluator.episodes=40",
                          "evaluator.num_envs=40"])
    before, after = scores(config, 1000, tmp_path)
    assert before < 0.85 <= after, (before, after)


def test_stochastic_muzero_bets_where_the_coin_favours_it(tmp_path):
    """Stochastic MuZero with the coin as the chance outcome (true codes): of 8 cues, 4 say heads 95% of the
    time and 4 say 5%; a bet wins 1 on heads and loses 1 on tails, keeping out gets 0. The value of a bet is
    the chance node's sum of each outcome's reward weighted by its probability: betting on exactly the 4
    good cues makes 0.45 on average, a mistake on one cue 0.34, and any fixed choice 0 (an untrained
    network: -0.12 to 0.23 here, by the luck of its afterstate heads, which start random). 2,000 one-step
    episodes keep the luck of the coin to about 0.012 either way. Mutation: the search's chance step given
    the other outcome's code (0.0; -0.43 in an earlier version of this test: it bets on the bad cues)."""
    config = tier_config(["env.id=zenzero.testing.toys:BiasedCoin",
                          "env.kwargs.heads=[0.95,0.05,0.95,0.05,0.95,0.05,0.95,0.05]",
                          "algorithm.search=stochastic", "algorithm.true_chance_codes=true",
                          "algorithm.num_chance_outcomes=2", "algorithm.num_simulations=16", "algorithm.unroll_steps=1",
                          "algorithm.td_steps=1", "arranger.capacity=500", "evaluator.episodes=2000",
                          "evaluator.num_envs=500"])
    before, after = scores(config, 600, tmp_path)
    assert before < 0.4 <= after, (before, after)


def test_alphazero_learns_which_nim_piles_lose(tmp_path):
    """AlphaZero on Nim (21 stones, take 1 to 3, the last stone wins): the player to move loses on a multiple
    of 4, which a search of 16 simulations cannot see from 21; the value net has to learn it from the games'
    outcomes, each seen from the player to move. Moving first, a perfect player wins every game; against
    the perfect player the agent wins only if it leaves a multiple of 4 every time. Untrained: 0-5% of 20
    games. Mutations: the other player's rewards counted as the mover's in the value targets (0%), the
    search's backup never changing the players' view (0%), the value targets' sign flipped (0%)."""
    config = tier_config(["env.id=nim", "env.kwargs.pile=21", "algorithm.search=alphazero", "algorithm.unroll_steps=0",
                          "algorithm.td_steps=30", "algorithm.discount=1.0", "algorithm.value_support_size=0",
                          "algorithm.reward_support_size=0", "algorithm.num_simulations=16", "arranger.capacity=1000",
                          "arranger.replay_ratio=16"])
    before, after = scores(config, 600, tmp_path, lambda c, m: wins_moving_first(c, m, 20))
    assert before < 0.9 <= after, (before, after)
