# MuZero on TicTacToe: the same game, network and evaluation as tictactoe_alphazero.yaml, planning with a
# learned model instead of the rules (the paper's observation O1 compares the two). From the paper's MuZero
# settings for board games (its Gomoku table): discount 1, categorical supports of 10, no consistency loss
# (the paper finds it does not help on boards), segments of a whole game and TD steps to its end (9 here);
# an unroll of 3 (a game has at most 9 moves). Illegal moves are masked at the root only: below it the
# learned model plans over every cell.
# Its run stops at the first bar (no loss in 200 games against the perfect player), without the AlphaZero
# config's epsilon-greedy self-play and longer budget, as when O1 was measured (bench/RESULTS.md).
base: tictactoe_alphazero.yaml
run:
  name: tictactoe-muzero
  goal_return: 0.0
  max_env_steps: 0
  max_wall_s: 1800
algorithm:
  search: muzero
  epsilon: 0.0
  value_support_size: 10
  reward_support_size: 10
  unroll_steps: 3
  td_steps: 9
