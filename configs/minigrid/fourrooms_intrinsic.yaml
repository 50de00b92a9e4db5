# MuZero with RND curiosity (IntrinsicExploration) on MiniGrid-FourRooms: four rooms joined by gaps, the
# agent and the goal placed at random each episode. As empty8x8_intrinsic.yaml (base), with episodes of 300
# steps (FourRooms' own limit is 100), 10 evaluation episodes (the layouts vary) and a 500,000-step budget
# (run.max_env_steps).
base: empty8x8_intrinsic.yaml
run:
  name: minigrid-fourrooms-intrinsic
  max_wall_s: 14400
  max_env_steps: 500000
env:
  id: MiniGrid-FourRooms-v0
algorithm:
  temperature_decay_steps: 30000
evaluator:
  episodes: 10
