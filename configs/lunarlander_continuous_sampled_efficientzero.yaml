# Sampled EfficientZero on LunarLanderContinuous-v3 (2 continuous actions in [-1, 1]: main and side engine;
# 8 observations): pendulum_sampled_efficientzero.yaml's algorithm (a tanh-squashed Gaussian, K 20, 50
# simulations, entropy 0.005, gradient clip 0.5: the LightZero paper's continuous-control table) on
# lunarlander_muzero.yaml's network and budget (256 hidden, 128 latent; supports 30 and 15; two collectors
# and a replay ratio of 16 for episodes of up to 1,000 steps). Goal 200, the env's solved threshold.
# lunarlander_continuous_sampled_efficientzero_factored.yaml: 7 bins per dimension instead (the paper's 7).
base: pendulum_sampled_efficientzero.yaml
run:
  name: lunarlander-continuous-sampled-efficientzero
  goal_return: 200.0
  collectors: 2
env:
  id: LunarLanderContinuous-v3
algorithm:
  hidden_size: 256
  latent_size: 128
  value_support_size: 30
  reward_support_size: 15
  lstm_hidden_size: 128
  temperature_schedule: [[0, 1.0]]
arranger:
  capacity: 1000000
  min_size: 2000
  replay_ratio: 16
