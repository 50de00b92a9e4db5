# AlphaZero on Go 9x9 (OpenSpiel's rules: area scoring, komi 7.5, suicide illegal, ko; a game ends after two
# passes, or at 324 moves). As configs/connect_four_alphazero.yaml, with:
# - observations of 17 planes: the stones of both players now and in the 7 positions before, and the player
#   to move (AlphaGo Zero's);
# - Dirichlet alpha 0.1 (AlphaZero's 0.03 was for 362 moves; it scales inversely with the legal moves, 82
#   here), td_steps 324 (the longest game);
# - 50 simulations, three residual blocks of 32 channels: what two CPU cores can train in a few hours;
# - 48 games per collector (a batch of 48 costs less than twice one of 16, as for Gomoku) and a replay ratio
#   of 8 (as Connect Four's): on two cores the collector is the bottleneck, and a learner step is cheap;
# - measured (bench/RESULTS.md): 1 h 55 min beside a Gumbel AlphaZero run on the same two cores, about
#   165,000 env steps and 4,900 learner steps: 55-70% against random from 75,000 env steps on, not the 90% of
#   issue 11. pUCT's self-play settled into games of about 35 moves ending in two early passes, where Gumbel
#   AlphaZero's (--set algorithm.search=gumbel_alphazero, as good against random) kept games of about 100;
#   the agent passes with a winning value and the random player takes the empty points;
# - so the agent passes only while the board's area count does not lose for it (`pass_rule: not_losing`, in
#   self-play and evaluation; opponents and people pass as the rules allow): under these rules a pass while
#   behind lets the opponent win by passing back. Measured (bench/RESULTS.md, "Go 9x9 with the pass rule"): 1 h
#   50 min alone, 236,688 env steps, 93% of 100 games against random (81% with the same weights and
#   pass_rule always); 0 of 20 against GNU Go level 1;
# - evaluation: 20 games against random moves every 25 minutes (a round takes a core for minutes);
#   `zenzero gtp` and bench/probes/gnugo_match.py play GNU Go.
run:
  name: go9-alphazero
  goal_return: 2.0       # out of reach: the run goes on to max_wall_s
  max_wall_s: 14400
  collectors: 1
env:
  id: go
  kwargs: {board_size: 9, komi: 7.5, pass_rule: not_losing}
algorithm:
  network: resnet
  downsample: false
  channels: 32
  res_blocks: 3
  head_channels: 8
  hidden_size: 64
  value_support_size: 0   # a scalar value head, as the paper's AlphaZero
  reward_support_size: 0
  search: alphazero
  discount: 1.0
  unroll_steps: 0
  td_steps: 324
  num_simulations: 50
  dirichlet_alpha: 0.1
  dirichlet_weight: 0.25
  temperature_schedule: [[0, 1.0]]
  value_loss_weight: 1.0
  policy_loss_weight: 1.0
collector:
  num_envs: 48
  segment_length: 100
arranger:
  capacity: 300000
  min_size: 5000
  replay_ratio: 8
learner:
  batch_size: 256
  learning_rate: 0.001
  publish_interval: 50
  checkpoint_interval: 500
evaluator:
  episodes: 20
  opponent: random
  min_interval_s: 1500
