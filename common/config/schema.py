"""The config dataclasses: one per service, one for the algorithm and one for the environment, gathered in
`Config`. Every field carries a one-line doc and, where it applies, a range (`option`), which
`zenzero.config.loader` checks and `zenzero.config.docs` prints.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


def option(default: Any, doc: str, *, min: float | None = None, max: float | None = None,
           choices: tuple | None = None, min_exclusive: bool = False):
    """A dataclass field with its documentation and allowed range."""
    meta = {"doc": doc, "min": min, "max": max, "choices": choices, "min_exclusive": min_exclusive}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class RunConfig:
    """The run as a whole: its name, goal and limits, and what the launcher starts on one machine."""

    # identity and goal
    name: str = option("cartpole-muzero", "run name; every key expression starts with zenzero/<name>/")
    goal_return: float | None = option(195.0, "the launcher stops the run when the evaluator's mean return reaches "
                                              "this (null: no goal, the run goes on to its other limits)")
    max_wall_s: float = option(3600.0, "the launcher stops the run (exit 3) after this many seconds", min=1.0)
    max_env_steps: int = option(0, "the launcher stops the run (exit 0, after evaluating the final weights) once the "
                                   "collectors have made this many env steps: a budget such as Atari 100k "
                                   "(0: no limit)", min=0)
    seed: int = option(0, "base seed: every service's random stream derives from it through one numpy "
                             "SeedSequence (zenzero.config.seeds)", min=0)
    # what the launcher starts on one machine
    collectors: int = option(2, "number of collector processes the launcher starts", min=0)
    runs_dir: str = option("runs", "folder under which the launcher creates the run directory")
    progress_interval_s: float = option(5.0, "seconds between the launcher's progress lines", min=0.1)
    final_eval_timeout_s: float = option(60.0, "on a stop before the goal, the launcher stops the learner first and "
                                         "waits up to this long, or twice the longest evaluation round so far if "
                                         "that is longer, for the evaluator to evaluate its final weights (a round "
                                         "in progress on older weights gives way to them; 0: no final "
                                         "evaluation)", min=0.0)
    # supervision: what the launcher does when a service it started dies
    restart_limit: int = option(5, "restarts of one service within run.restart_window_s before the launcher gives up "
                                   "and ends the run with its log (0: never restart, a crash ends the run)", min=0)
    restart_window_s: float = option(600.0, "the window over which a service's restarts are counted", min=1.0)
    restart_backoff_s: float = option(1.0, "seconds before the first restart of a service; doubled for each further "
                                           "restart in the window while it dies within a minute of its start, at "
                                           "most 30", min=0.0)


@dataclass(frozen=True)
class BusConfig:
    """How the services reach each other over zenoh."""

    mode: str = option("client", "zenoh mode of the services", choices=("client", "peer"))
    router: str = option("tcp/127.0.0.1:7447", "endpoint the launcher's router listens on and services connect to")
    multicast_scouting: bool = option(False, "zenoh multicast scouting (off: peers are found through the router)")
    connect_timeout_s: float = option(30.0, "seconds a service waits for the peers it needs before giving up", min=0.1)


@dataclass(frozen=True)
class EnvConfig:
    """The environment: a gymnasium id, a game of zenzero.games, a PettingZoo module or a `module:Class` of yours."""

    id: str = option("CartPole-v0", "gymnasium environment id, a board game, 2048, a PettingZoo module "
                                    "(mpe2.simple_spread_v4), gobigger/<config> (gobigger/st_t2p2), or "
                                    "module:Class of an env of your own")
    kwargs: dict = option({}, "keyword arguments passed to the environment's constructor")
    action_bins: int = option(0, "Box actions: each dimension discretised into this many evenly spaced values from "
                                 "low to high, a factored action space (0: continuous)", min=0)
    # images (zenzero.envs.images): Atari (ALE/<Game>-v5, <Game>NoFrameskip-v4) and MinAtar (MinAtar/<game>)
    frame_stack: int = option(4, "images: frames stacked along the channels into one observation", min=1)
    frame_skip: int = option(4, "Atari: frames each action repeats (the last two max-pooled)", min=1)
    screen_size: int = option(64, "Atari: frames resized to this square (MuZero, EfficientZero: 96; LightZero: 64)",
                              min=8)
    grayscale: bool = option(True, "Atari: grey frames (false: RGB, 3 channels per frame)")
    noop_max: int = option(30, "Atari: episodes start with up to this many no-op actions", min=0)
    clip_rewards: bool = option(True, "Atari: training rewards clipped to their sign (the evaluator reports raw "
                                      "scores)")
    episode_life: bool = option(True, "Atari: a lost life ends the training episode (the evaluator plays whole games)")
    # MiniGrid (zenzero.envs.minigrid): MiniGrid-... and BabyAI-... ids
    minigrid_obs: str = option("symbolic", "MiniGrid: the agent's view one-hot encoded as planes [24, 7, 7] (symbolic) "
                                           "or rendered as RGB pixels [3, 56, 56] (image)",
                               choices=("symbolic", "image"))
    minigrid_actions: list = option([], "MiniGrid: the actions the agent may play, by MiniGrid's names (left, right, "
                                        "forward, pickup, drop, toggle, done), the others masked as illegal, e.g. "
                                        "[left, right, forward] where the world uses no other (MiniGrid-Empty, "
                                        "FourRooms); empty: all seven")
    # many agents (zenzero.envs.multiagent): PettingZoo parallel envs, e.g. mpe2.simple_spread_v4
    agent_id: bool = option(False, "many agents: a one-hot of the agent's slot appended to its observation (one shared "
                                   "network for agents of different roles)")
    training_reward: str = option("env", "many agents: what the collectors train on: the env's rewards, or "
                                         "difference rewards (MPE simple_spread_v4 and simple_tag_v4: each agent's "
                                         "share of a reward its team shares, the team's reward less what it would "
                                         "be without the agent; zenzero.envs.credit); the evaluator reports the "
                                         "env's", choices=("env", "difference"))


@dataclass(frozen=True)
class AlgorithmConfig:
    """MuZero and its relatives as switches; defaults are the paper's (LightZero, Table: MuZero on Atari)."""

    # model (see zenzero.models.registry)
    network: str = option("mlp", "network: mlp (vector observations), resnet (images [C, H, W], board planes) or "
                                 "module:Class of your own")
    hidden_size: int = option(128, "width of the hidden layers of the MLP networks and heads", min=1)
    latent_size: int = option(64, "mlp: size of the latent state", min=1)
    latent_scale: str = option("minmax", "latent states of the representation and dynamics: min-max scaled to [0, 1] "
                                         "per sample (the MuZero paper's) or none (LightZero's MLP default)",
                               choices=("minmax", "none"))
    zero_init_heads: bool = option(False, "the last layers of the policy, value and reward heads start at zero (an "
                                          "untrained network: uniform policy, value and reward 0; LightZero's default)")
    normalize_obs: bool = option(False, "mlp: observations normalised by the running mean and variance of those "
                                        "trained on (saved with the weights; MuJoCo)")
    channels: int = option(64, "resnet: channels of the residual blocks", min=1)
    res_blocks: int = option(1, "resnet: residual blocks in each of representation, dynamics and prediction", min=0)
    downsample: bool = option(True, "resnet: cut frames 16-fold in the representation (Atari); false for boards")
    head_channels: int = option(16, "resnet: channels of the 1x1 conv before each head's MLP", min=1)
    value_support_size: int = option(300, "categorical value support covers [-n, n] after the value transform (0: a "
                                          "scalar value head trained by squared error, AlphaZero's)", min=0)
    reward_support_size: int = option(300, "categorical reward support covers [-n, n] after the value transform (0: "
                                           "a scalar reward head)", min=0)
    value_prefix_horizon: int = option(0, "EfficientZero's value prefix: the reward head is an LSTM over the unroll "
                                          "predicting the sum of rewards since its last reset, reset every this many "
                                          "steps, in the search and the learner alike (EfficientZero: 5; 0: per-step "
                                          "rewards)", min=0)
    lstm_hidden_size: int = option(64, "value prefix: hidden size of the LSTM (EfficientZero's Atari: 512)", min=1)
    # targets
    discount: float = option(0.997, "discount factor", min=0.0, max=1.0)
    unroll_steps: int = option(5, "number of steps the dynamics network is unrolled in training (0 for AlphaZero, "
                                  "which has no dynamics to train)", min=0)
    td_steps: int = option(5, "n of the n-step value targets", min=1)
    value_bootstrap: str = option("stored", "what n-step value targets bootstrap from: stored (the search value "
                                            "stored with the position n steps on) or target (the learner's target "
                                            "network, updated every learner.target_update_interval steps)",
                                  choices=("stored", "target"))
    off_policy_correction_age: int = option(0, "EfficientZero's off-policy correction: a position's TD horizon is "
                                               "td_steps - (its age // this), at least 1, its age counted in replay "
                                               "rows written since it (one per env step, one per segment); "
                                               "EfficientZero: 0.3 x the run's env steps, 30,000 for Atari 100k "
                                               "(0: off)", min=0)
    # search (see zenzero.algorithms: the table of algorithms, whose entries this names)
    search: str = option("muzero", "the algorithm, an entry of zenzero.algorithms.ALGORITHMS: muzero (pUCT), gumbel "
                                   "(Gumbel MuZero), sampled (Sampled MuZero), stochastic (Stochastic MuZero), "
                                   "alphazero (pUCT with the game's rules as the model), gumbel_alphazero (the "
                                   "Gumbel rule with the game's rules) or sampled_alphazero (K sampled actions per "
                                   "node with the game's rules)")
    num_simulations: int = option(50, "simulations per search", min=1)
    pb_c_init: float = option(1.25, "pUCT c1", min=0.0)
    pb_c_base: float = option(19652.0, "pUCT c2", min=1.0)
    q_range_floor: float = option(0.0, "pUCT: the smallest Q range the tree's min-max normalisation divides by "
                                      "(EfficientZero's 0.01): Q values that differ by less stay close in the "
                                      "pUCT score instead of being stretched to [0, 1]; 0: none, as in MuZero",
                                  min=0.0)
    dirichlet_alpha: float = option(0.3, "Dirichlet noise alpha at the root", min=0.0, min_exclusive=True)
    dirichlet_weight: float = option(0.25, "weight of the Dirichlet noise in the root priors", min=0.0, max=1.0)
    max_considered_actions: int = option(16, "gumbel: actions considered at the root", min=1)
    gumbel_scale: float = option(1.0, "gumbel: scale of the Gumbel noise when collecting (0 in evaluation)", min=0.0)
    num_sampled_actions: int = option(20, "sampled, sampled_alphazero: actions sampled at each node (K)", min=1)
    sampling_temperature: float = option(1.0, "sampled, sampled_alphazero: the K actions are drawn from "
                                              "pi^(1/this) (the Sampled MuZero paper's beta; 1: from the policy "
                                              "itself), the priors corrected by pi / beta", min=0.0,
                                         min_exclusive=True)
    num_chance_outcomes: int = option(32, "stochastic: size of the chance outcomes' codebook (the LightZero paper's "
                                           "2048: 16 x the chance tiles)", min=1)
    true_chance_codes: bool = option(False, "stochastic: the env's own chance outcomes as codes (num_chance_outcomes "
                                            "must be the env's) instead of the learned chance encoder's")
    # exploration (see zenzero.acting.exploration): [learner step, temperature] pairs; the last pair whose step is
    # reached applies
    temperature_schedule: list = option([[0, 1.0], [500000, 0.5], [750000, 0.25]],
                                        "visit-count softmax temperature by learner step: [[step, temperature], ...]; "
                                        "one pair is a fixed temperature (the launcher notes the temperatures that "
                                        "run.max_env_steps ends before)")
    temperature_decay_steps: int = option(0, "the paper's temperature schedule over this many learner steps: 1, then "
                                             "0.5 from 50% and 0.25 from 75% of them (0: temperature_schedule "
                                             "applies; set one of the two)", min=0)
    epsilon: float = option(0.0, "epsilon-greedy: collectors play a uniformly random legal action instead of the "
                                 "search's with this probability (after the decay; 0: never)", min=0.0, max=1.0)
    epsilon_decay_steps: int = option(0, "epsilon-greedy: a collector's probability falls linearly from 1 to epsilon "
                                         "over its first this many env steps (0: epsilon from the start)", min=0)
    rnd: bool = option(False, "RND curiosity: an intrinsic reward, the min-max normalised error of a trained "
                              "predictor of a fixed random network of the next observation, added to the extrinsic "
                              "reward in the learner's targets (zenzero.learning.rnd)")
    rnd_weight: float = option(1 / 300, "RND: beta, the weight of the intrinsic reward (1/300: an episode of 300 "
                                        "steps gains at most 1, the largest extrinsic return of MiniGrid)", min=0.0)
    rnd_hidden_size: int = option(128, "RND: width of the hidden layers of the target and predictor networks", min=1)
    rnd_output_size: int = option(64, "RND: size of the target and predictor networks' outputs", min=1)
    rnd_learning_rate: float = option(1e-3, "RND: Adam learning rate of the predictor", min=0.0, min_exclusive=True)
    # loss (see zenzero.learning.losses): the terms with a weight above 0 are summed
    value_loss_weight: float = option(0.25, "weight of the value loss", min=0.0)
    reward_loss_weight: float = option(1.0, "weight of the reward loss", min=0.0)
    policy_loss_weight: float = option(1.0, "weight of the policy loss", min=0.0)
    entropy_loss_weight: float = option(0.0, "weight of the policy entropy bonus", min=0.0)
    chance_loss_weight: float = option(1.0, "stochastic: weight of the afterstates' chance prediction loss (their "
                                            "value Q's loss weighs as the value's)", min=0.0)
    commitment_loss_weight: float = option(1.0, "stochastic: weight of the chance encoder's commitment loss (its "
                                                "softmax towards the one-hot code)", min=0.0)
    consistency_loss_weight: float = option(0.0, "weight of EfficientZero's self-supervised consistency loss between "
                                                 "the dynamics' latents and the next observations' (MuZero w/ SSL: 2)",
                                            min=0.0)
    projection_size: int = option(128, "width of the consistency loss's projection heads", min=1)
    augmentation: list = option([], "image augmentations of the learner's batches, of shift and intensity "
                                    "(EfficientZero: both; images [C, H, W] only)")


@dataclass(frozen=True)
class CollectorConfig:
    """Self-play processes: batched search over several environments, game segments to the arranger."""

    num_envs: int = option(8, "environments stepped together by one collector (one batched search)", min=1)
    segment_length: int = option(200, "positions per game segment (200 for control, 400 for Atari)", min=1)
    max_unacked_segments: int = option(64, "segments kept until the arranger acknowledges them; then collecting pauses",
                                       min=1)
    resend_after_s: float = option(5.0, "resend unacknowledged segments after this long without an acknowledgement "
                                        "(counted from the last one, or from the send if none was outstanding)",
                                   min=0.1)
    metrics_interval_s: float = option(2.0, "seconds between metrics messages", min=0.1)
    env_step_timeout_s: float = option(60.0, "an env step that takes longer fails like one that raises: the env is "
                                             "reset and its episode's unsent steps dropped (0: no limit)", min=0.0)


@dataclass(frozen=True)
class ArrangerConfig:
    """The replay buffer: throughput limiter, priorities, reanalyze, datasets and snapshots."""

    capacity: int = option(1_000_000, "replay capacity in transitions; the oldest segments are evicted first", min=1)
    min_size: int = option(1000, "transitions stored before the first batch is served", min=1)
    # the replay ratio, enforced by a throughput limiter (Reverb's SampleToInsertRatio, counted in positions: one
    # position per env step collected, one per position of a batch sampled)
    replay_ratio: float = option(0.0, "sampled positions per collected env step; the collectors pause while the "
                                      "learner is behind it, the learner while it is ahead (0: no limit)", min=0.0)
    error_buffer: float = option(0.0, "half-width of the allowed band around min_size * replay_ratio "
                                      "(0: twice the smallest band that cannot deadlock)", min=0.0)
    # prioritized replay
    prioritized: bool = option(True, "sample positions in proportion to priority^alpha (false: uniformly)")
    priority_alpha: float = option(0.6, "priority exponent", min=0.0)
    priority_beta: float = option(0.4, "importance-weight exponent at the start, annealed to 1", min=0.0, max=1.0)
    beta_anneal_batches: int = option(100_000, "batches over which beta is annealed to 1", min=1)
    # reanalyze: fresh policy targets by re-running the search with the newest weights, in worker processes
    reanalyze_ratio: float = option(0.0, "fraction of each batch's positions whose policy targets are recomputed "
                                         "(and their value targets' bootstraps, with algorithm.value_bootstrap "
                                         "stored; with target the learner's target network gives them all); "
                                         "EfficientZero: 0.99", min=0.0, max=1.0)
    reanalyze_workers: int = option(1, "reanalyze worker processes the launcher starts when reanalyze_ratio > 0", min=0)
    reanalyze_ahead: int = option(4, "reanalyzed batches prepared ahead of the learner's requests", min=1)
    reanalyze_wait: bool = option(True, "with reanalyze on, the learner is served reanalyzed batches only and waits "
                                        "for the workers, as EfficientZero's and LightZero's learners do (false: a "
                                        "plainly sampled batch when none is ready, so that the share reanalyzed, "
                                        "the arranger's reanalyzed_batches / batches_served, depends on the workers "
                                        "keeping up)")
    reanalyze_root_noise: bool = option(True, "reanalyze searches add the collectors' root noise (Dirichlet, or the "
                                              "Gumbel noise of Gumbel search), as EfficientZero and LightZero do "
                                              "(false: searched as the evaluator does)")
    reanalyzer_metrics_interval_s: float = option(2.0, "seconds between a reanalyze worker's metrics messages",
                                                  min=0.1)
    # datasets (offline training, as MuZero Unplugged): files of length-prefixed segment messages
    dataset_out: str = option("", "append every stored segment to this dataset file (empty: none)")
    dataset_in: str = option("", "load the segments of this dataset file at start (empty: none); with "
                                 "run.collectors 0 the run trains from it alone")
    # durability
    snapshot_interval_s: float = option(30.0, "seconds between snapshots of the replay (segments are logged at once)",
                                        min=0.1)
    max_pending_segments: int = option(256, "received segments held while inserts are closed", min=1)
    limiter_interval_s: float = option(1.0, "seconds between limiter messages (also sent on every change)", min=0.05)
    metrics_interval_s: float = option(2.0, "seconds between metrics messages", min=0.1)


@dataclass(frozen=True)
class LearnerConfig:
    """Training of the networks: batches, optimiser, weight publications and checkpoints."""

    batch_size: int = option(256, "positions per training batch", min=1)
    # the optimiser and its schedule (zenzero.learning.optim): LightZero's Adam at 0.003 by default; the MuZero
    # paper's is sgd (momentum 0.9, 0.05, exponential decay 0.1 over 350,000 steps), EfficientZero's sgd
    # (0.2, warm-up 1,000 steps, step decay 0.1 at 100,000), UniZero's adamw
    optimizer: str = option("adam", "adam (L2 weight decay added to the gradient), adamw (decoupled weight decay) "
                                    "or sgd (with momentum and L2 weight decay)", choices=("adam", "adamw", "sgd"))
    learning_rate: float = option(3e-3, "learning rate (the schedule's peak)", min=0.0, min_exclusive=True)
    weight_decay: float = option(1e-4, "weight decay: L2 for adam and sgd, decoupled for adamw", min=0.0)
    momentum: float = option(0.9, "sgd: momentum", min=0.0, max=1.0)
    warmup_steps: int = option(0, "learner steps over which the rate rises linearly to learning_rate (0: none)",
                               min=0)
    lr_schedule: str = option("constant", "the rate after the warm-up: constant, exponential (times lr_decay_rate "
                                          "every lr_decay_steps, smoothly: MuZero's), step (the same in steps: "
                                          "EfficientZero's) or cosine (to 0 over lr_decay_steps)",
                              choices=("constant", "exponential", "step", "cosine"))
    lr_decay_steps: int = option(100_000, "the schedule's period in learner steps after the warm-up (exponential, "
                                          "step: per decay; cosine: to 0)", min=1)
    lr_decay_rate: float = option(0.1, "exponential, step: the factor the rate falls by every lr_decay_steps",
                                  min=0.0, max=1.0, min_exclusive=True)
    grad_clip: float = option(10.0, "max gradient norm", min=0.0, min_exclusive=True)
    publish_interval: int = option(50, "learner steps between weight publications", min=1)
    target_update_interval: int = option(100, "learner steps between copies of the network into its target network "
                                              "(algorithm.value_bootstrap: target)", min=1)
    priority_reward_weight: float = option(0.0, "the priorities it sends: |value error| at the sampled position "
                                                "plus this times the largest |reward error| over its unroll (0: the "
                                                "value error alone); a rare reward (MiniGrid's goal) is then sampled "
                                                "more until the reward head has learned it", min=0.0)
    max_steps: int = option(0, "stop after this many learner steps (0: no limit)", min=0)
    checkpoint_interval: int = option(1000, "learner steps between checkpoints in the run directory", min=1)
    batch_timeout_s: float = option(10.0, "seconds to wait for the arranger's answer to a batch request", min=0.1)
    metrics_interval_s: float = option(2.0, "seconds between metrics messages", min=0.1)


@dataclass(frozen=True)
class EvaluatorConfig:
    """Evaluation episodes played with the newest weights and no exploration noise."""

    episodes: int = option(20, "episodes per evaluation", min=1)
    num_envs: int = option(32, "evaluation episodes (or board games) played at once (envs open together, "
                               "searched as one batch); more are played in rounds of this many", min=1)
    num_simulations: int = option(0, "simulations per search in evaluation (0: the algorithm's)", min=0)
    opponent: str = option("random", "board games: the fixed opponent played, half the games as each side: random, "
                                     "lookahead (wins if it can, blocks if it must), perfect (exact negamax; "
                                     "TicTacToe only) or mcts (pure MCTS with random rollouts)",
                           choices=("random", "lookahead", "perfect", "mcts"))
    opponent_simulations: int = option(200, "board games: simulations per move of the mcts opponent", min=1)
    ladder: list = option([], "board games: a fixed ladder of opponents the agent is rated against each round, an "
                              "Elo-style rating with the first at 0 (eval_elo), e.g. [random, lookahead, mcts200, "
                              "mcts1000]; empty: none")
    ladder_games: int = option(20, "board games: games against each ladder member per round (and per pair in the "
                                   "ladder's own round robin at start)", min=2)
    baselines: list = option([], "fixed policies played once on the same episodes, their returns published beside "
                                 "the agent's (baseline_<name>_return_mean) and drawn by zenzero plot: random, "
                                 "spread_heuristic (MPE simple_spread); empty: none")
    versus: list = option([], "many agents in teams: each team also plays with the agent against the others "
                              "playing a baseline of this list (eval_vs_<name>_team_return_<team>), so that each "
                              "side's learning shows against a fixed opponent: random; empty: none")
    min_interval_s: float = option(0.0, "seconds to wait between two evaluations", min=0.0)
    metrics_interval_s: float = option(2.0, "seconds between metrics messages (besides one after each evaluation)",
                                       min=0.1)


@dataclass(frozen=True)
class Config:
    run: RunConfig = field(default_factory=RunConfig)
    bus: BusConfig = field(default_factory=BusConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    algorithm: AlgorithmConfig = field(default_factory=AlgorithmConfig)
    collector: CollectorConfig = field(default_factory=CollectorConfig)
    arranger: ArrangerConfig = field(default_factory=ArrangerConfig)
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    evaluator: EvaluatorConfig = field(default_factory=EvaluatorConfig)
