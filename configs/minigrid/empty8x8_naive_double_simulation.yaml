# The exploration study's NaiveDoubleSimulation: Naive (empty8x8_muzero.yaml) with twice the simulations.
base: empty8x8_muzero.yaml
run:
  name: minigrid-empty8x8-naive-double-simulation
algorithm:
  num_simulations: 100
