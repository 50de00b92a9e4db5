# EfficientZero on MinAtar seaquest: breakout_efficientzero.yaml on another game of the suite.
base: breakout_efficientzero.yaml
run:
  name: minatar-seaquest-efficientzero
  goal_return: 1.0e+9  # no goal: the run stops at run.max_wall_s
env:
  id: MinAtar/seaquest
