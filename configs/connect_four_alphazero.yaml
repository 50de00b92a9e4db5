# AlphaZero on Connect Four (6 rows of 7, OpenSpiel's rules). As configs/tictactoe_alphazero.yaml, with:
# - a larger conv net than TicTacToe's (two residual blocks of 32 channels in the representation and the
#   prediction; 64 channels made the collector 3x slower on a CPU);
# - 50 simulations instead of the paper's 100: two CPU cores collect about twice as many games so, and the
#   evaluator's mcts opponent is a fixed budget in any case;
# - Dirichlet alpha 1.0 (AlphaZero scales alpha inversely with the number of legal moves: 0.03 for Go's 362,
#   0.3 for chess's ~35; Connect Four has 7), td_steps 42 (the longest game);
# - Adam at 0.001 and a replay ratio of 8;
# - 48 games per collector (16 before): the network is most of a move's time and a batch of 48 costs less
#   than twice one of 16 (bench/perf/board_rules.py, on Gomoku: 14.5, 24.0, 34.4 env steps/s at 16, 32, 48);
# - evaluation: 100 games against pure MCTS with 200 random-rollout simulations (issue 11's bar: at least
#   70% won as each side), a round every 4 minutes at most; the run goes on to max_wall_s unless it wins 95%
#   (mean outcome 0.9). No ladder: `--set evaluator.ladder=[random,lookahead,mcts200,mcts1000]` adds an
#   Elo-style rating against those (random at 0), 20 games against each every round, at the cost of the
#   collector's share of the cores (the 1,000-simulation games are most of it).
run:
  name: connect-four-alphazero
  goal_return: 0.9
  max_wall_s: 7200
  collectors: 1
env:
  id: connect_four
algorithm:
  network: resnet
  downsample: false
  channels: 32
  res_blocks: 2
  head_channels: 8
  hidden_size: 64
  value_support_size: 0   # a scalar value head, as the paper's AlphaZero
  reward_support_size: 0
  search: alphazero
  discount: 1.0
  unroll_steps: 0
  td_steps: 42
  num_simulations: 50
  dirichlet_alpha: 1.0
  dirichlet_weight: 0.25
  temperature_schedule: [[0, 1.0]]
  value_loss_weight: 1.0
  policy_loss_weight: 1.0
collector:
  num_envs: 48
  segment_length: 42
arranger:
  capacity: 200000
  min_size: 2000
  replay_ratio: 8
learner:
  batch_size: 256
  learning_rate: 0.001
  publish_interval: 50
  checkpoint_interval: 500
evaluator:
  episodes: 100
  opponent: mcts
  opponent_simulations: 200
  ladder: []
  min_interval_s: 240
