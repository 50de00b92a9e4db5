# MuZero on TicTacToe: the same game, network and evaluation as tictactoe_alphazero.yaml, planning with a
# learned model instead of the rules (the paper's observation O1 compares the two). From the paper's MuZero
# settings for board games (its Gomoku table): discount 1, categorical supports of 10, no consistency loss
# (the paper finds it does not help on boards), segments of a whole game and TD steps to its end (9 here);
# an unroll of 3 (a game has at most 9 moves). Illegal moves are masked at the root only: below it the
# learned model plans over every cell.
base: tictactoe_alphazero.yaml
run:
  name: tictactoe-muzero
algorithm:
  search: muzero
  value_support_size: 10
  reward_support_size: 10
  unroll_steps: 3
  td_steps: 9
