# MuZero on Gomoku 6x6: gomoku6_alphazero.yaml planning with a learned model (the paper's observation O1),
# with the paper's MuZero Gomoku settings: supports of 10, segments of 18 and TD steps 18, no consistency
# loss, 100 simulations; an unroll of 5 (MuZero's).
base: gomoku6_alphazero.yaml
run:
  name: gomoku6-muzero
algorithm:
  search: muzero
  value_support_size: 10
  reward_support_size: 10
  unroll_steps: 5
  td_steps: 18
collector:
  segment_length: 18
