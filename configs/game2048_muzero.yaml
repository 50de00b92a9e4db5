# MuZero on 2048: game2048_stochastic_muzero.yaml with MuZero's deterministic dynamics (the chance tile is
# not modelled: the learned dynamics must average over it). The comparison of the paper's observation O8.
base: game2048_stochastic_muzero.yaml
run:
  name: game2048-muzero
algorithm:
  search: muzero
