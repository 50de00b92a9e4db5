# MuZero on Atari Seaquest: pong_muzero.yaml on another game.
base: pong_muzero.yaml
run:
  name: atari-seaquest-muzero
  goal_return: 1.0e+9  # no goal: the run stops at learner.max_steps (100k) or run.max_wall_s
env:
  id: ALE/Seaquest-v5
