# EfficientZero on Atari MsPacman: pong_efficientzero.yaml on another game.
base: pong_efficientzero.yaml
run:
  name: atari-mspacman-efficientzero
  goal_return: 1.0e+9  # no goal: the run stops at learner.max_steps (100k) or run.max_wall_s
env:
  id: ALE/MsPacman-v5
