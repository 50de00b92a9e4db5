# Sampled EfficientZero on MuJoCo HalfCheetah-v5 (6 actions, 17 observations): hopper_sampled_efficientzero.yaml
# on another body; no early termination, so every episode runs its 1,000 steps.
base: hopper_sampled_efficientzero.yaml
run:
  name: halfcheetah-sampled-efficientzero
  goal_return: 5000.0
env:
  id: HalfCheetah-v5
