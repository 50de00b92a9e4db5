# AlphaZero on TicTacToe: the game's rules (OpenSpiel's) step the search, the network only evaluates
# positions; one network plays both sides. Values, and where they come from:
# - the paper's AlphaZero settings for board games (its Gomoku table): discount 1, policy and value loss
#   weights 1; value targets are the game's outcome from the view of the player to move (td_steps 9 reaches
#   past the end of every game, unroll_steps 0: AlphaZero has no dynamics to train);
# - a scalar value head trained by squared error (value_support_size 0: the paper's "no categorical
#   distribution in value modeling");
# - 25 simulations instead of the paper's 100 (TicTacToe has at most 9 moves), a small conv net (32 channels,
#   one block), a replay ratio of 16 and segments of one game;
# - goal: no loss in 200 games against the perfect player, half as each side (issue 11's bar), that is a
#   mean outcome of 0.
run:
  name: tictactoe-alphazero
  goal_return: 0.0
  max_wall_s: 1800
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
