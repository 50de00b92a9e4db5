# Sampled EfficientZero on BipedalWalker-v3 (4 continuous actions in [-1, 1], 24 observations, episodes of up
# to 1,600 steps; Box2D through gymnasium): lunarlander_continuous_sampled_efficientzero.yaml's settings,
# observations normalised by running statistics (its lidar and joint readings differ in scale). Goal 300,
# the env's solved threshold; on two cores this config is an end-to-end check, not a learning result.
base: lunarlander_continuous_sampled_efficientzero.yaml
run:
  name: bipedalwalker-sampled-efficientzero
  goal_return: 300.0
env:
  id: BipedalWalker-v3
algorithm:
  normalize_obs: true
