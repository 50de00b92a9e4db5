# MuZero with RND curiosity (IntrinsicExploration) on MiniGrid-KeyCorridorS3R3: find the key in one of the
# rooms off a corridor, unlock the door of another and pick up the ball behind it (the LightZero paper's
# hardest MiniGrid world). As empty8x8_intrinsic.yaml (base), with episodes of 300 steps (its own limit is
# 270), 10 evaluation episodes and a 1,000,000-step budget (run.max_env_steps).
base: empty8x8_intrinsic.yaml
run:
  name: minigrid-keycorridor-s3r3-intrinsic
  max_wall_s: 28800
  max_env_steps: 1000000
env:
  id: MiniGrid-KeyCorridorS3R3-v0
  minigrid_actions: []   # all seven: the key is picked up and the door opened (toggle)
algorithm:
  discount: 0.997   # the paper's: a goal 100 steps away is worth 0.74 (0.05 at Empty-8x8's 0.97)
  temperature_decay_steps: 60000
evaluator:
  episodes: 10
