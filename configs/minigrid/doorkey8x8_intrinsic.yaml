# MuZero with RND curiosity (IntrinsicExploration) on MiniGrid-DoorKey-8x8: pick up the key, open the locked
# door, reach the goal (a wall, the key and the door placed at random each episode). As
# empty8x8_intrinsic.yaml (base), with episodes of 300 steps (DoorKey-8x8's own limit is 640), 10 evaluation
# episodes and a 500,000-step budget (run.max_env_steps).
base: empty8x8_intrinsic.yaml
run:
  name: minigrid-doorkey8x8-intrinsic
  max_wall_s: 14400
  max_env_steps: 500000
env:
  id: MiniGrid-DoorKey-8x8-v0
  minigrid_actions: []   # all seven: the key is picked up and the door opened (toggle)
algorithm:
  discount: 0.997   # the paper's: a goal 100 steps away is worth 0.74 (0.05 at Empty-8x8's 0.97)
  temperature_decay_steps: 30000
evaluator:
  episodes: 10
