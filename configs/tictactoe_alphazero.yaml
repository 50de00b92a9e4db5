# AlphaZero on TicTacToe: the game's rules (OpenSpiel's) step the search, the network only evaluates
# positions; one network plays both sides. Values, and where they come from:
# - the paper's AlphaZero settings for board games (its Gomoku table): discount 1, policy and value loss
#   weights 1; value targets are the game's outcome from the view of the player to move (td_steps 9 reaches
#   past the end of every game, unroll_steps 0: AlphaZero has no dynamics to train);
# - a scalar value head trained by squared error (value_support_size 0: the paper's "no categorical
#   distribution in value modeling");
# - 25 simulations instead of the paper's 100 (TicTacToe has at most 9 moves), a small conv net (32 channels,
#   one block), a replay ratio of 16 and segments of one game;
# - epsilon-greedy self-play (epsilon 0.35: a collector plays a uniformly random legal move instead of the
#   search's 35% of the time), so that the value of a move that sets a trap counts the opponent's blunders;
# - 120,000 env steps (about 14 minutes alone here) and no goal: the evaluator plays 200 games against the
#   perfect player each round (issue 11's bar: no loss, a mean outcome of 0, reached by about 20,000 env
#   steps), but the agent needs the rest to win as often as it can against random (the bar's 95%). Run with
#   `python bench/probes/tictactoe_ceiling.py RUN/weights_final.pt --simulations 25 50 100` for its exact rates
#   (bench/RESULTS.md: 95.09% against random at 50 simulations, 95.30% at 100, never a loss; one seed).
run:
  name: tictactoe-alphazero
  goal_return: null
  max_env_steps: 120000
  max_wall_s: 2400
  collectors: 1
env:
  id: tictactoe
algorithm:
  network: resnet
  downsample: false
  channels: 32
  res_blocks: 1
  head_channels: 4
  hidden_size: 32
  value_support_size: 0
  reward_support_size: 0
  search: alphazero
  discount: 1.0
  unroll_steps: 0
  td_steps: 9
  num_simulations: 25
  dirichlet_alpha: 0.3
  dirichlet_weight: 0.25
  temperature_schedule: [[0, 1.0]]
  epsilon: 0.35
  value_loss_weight: 1.0
  policy_loss_weight: 1.0
collector:
  num_envs: 16
  segment_length: 9
arranger:
  capacity: 20000
  min_size: 500
  replay_ratio: 16
learner:
  batch_size: 256
  learning_rate: 0.003
  publish_interval: 50
evaluator:
  episodes: 200
  opponent: perfect
