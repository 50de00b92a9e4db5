# EfficientZero on Atari Qbert: pong_efficientzero.yaml on another game.
base: pong_efficientzero.yaml
run:
  name: atari-qbert-efficientzero
  goal_return: 1.0e+9  # no goal: the run stops at learner.max_steps (100k) or run.max_wall_s
env:
  id: ALE/Qbert-v5
