# AlphaZero on Gomoku 6x6 (five in a row; OpenSpiel's rules): the paper's AlphaZero Gomoku settings (board 6,
# discount 1, policy and value loss weights 1, 100 simulations) on the network of
# configs/connect_four_alphazero.yaml (a scalar value head: no categorical value), Dirichlet alpha 0.3 (36
# moves), td_steps 36 (the longest game); evaluation: 100 games against the lookahead bot (issue 11's bar: at
# least 70% won; and 95% against random, `zenzero eval`). From the base: 48 games per collector (`python
# bench/perf/board_rules.py --configs configs/gomoku6_alphazero.yaml --moves 6 --envs N`, alone: 14.5, 24.0 and 34.4
# env steps/s at 16, 32 and 48), a round every 4 minutes at most and no ladder, so that the evaluator's
# 100-simulation games leave the collector and the learner their share of the cores.
base: connect_four_alphazero.yaml
run:
  name: gomoku6-alphazero
env:
  id: gomoku
  kwargs: {size: 6}
algorithm:
  td_steps: 36
  num_simulations: 100
  dirichlet_alpha: 0.3
collector:
  segment_length: 36
evaluator:
  opponent: lookahead
