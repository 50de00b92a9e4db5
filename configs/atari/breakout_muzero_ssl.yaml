# MuZero w/ SSL on Atari Breakout: pong_muzero_ssl.yaml on another game.
base: pong_muzero_ssl.yaml
run:
  name: atari-breakout-muzero-ssl
  goal_return: 1.0e+9  # no goal: the run stops at learner.max_steps (100k) or run.max_wall_s
env:
  id: ALE/Breakout-v5
