# Sampled EfficientZero on MuJoCo Walker2d-v5 (6 actions, 17 observations): hopper_sampled_efficientzero.yaml
# on another body.
base: hopper_sampled_efficientzero.yaml
run:
  name: walker2d-sampled-efficientzero
  goal_return: 3000.0
env:
  id: Walker2d-v5
