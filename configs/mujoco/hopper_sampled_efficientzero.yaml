# Sampled EfficientZero on MuJoCo Hopper-v5 (3 continuous actions in [-1, 1], 11 observations, episodes of up
# to 1,000 steps; the `mujoco` package through gymnasium, `pip install -e '.[mujoco]'`). The LightZero paper's
# continuous-control settings (K 20, 50 simulations, entropy 0.005, gradient clip 0.5, Adam at 0.003, batch
# 256, discount 0.997, unroll 5, TD 5, consistency loss 2, value prefix every 5 steps), and:
# - observations normalised by running statistics (algorithm.normalize_obs; positions and velocities differ
#   in scale by orders of magnitude);
# - an MLP of 256 hidden and 128 latent (LightZero's MuJoCo latent is 256);
# - supports of 60 (value) and 10 (value prefix): after the value transform discounted returns to about
#   3,000 (1,000 steps of a few reward points each) and 5-step prefixes to about 50;
# - two collectors of 8 envs and a replay ratio of 16.
# On two cores these configs are end-to-end checks (issue 12: at least 200 learner steps), not learning results.
base: ../pendulum_sampled_efficientzero.yaml
run:
  name: hopper-sampled-efficientzero
  goal_return: 3000.0
  collectors: 2
env:
  id: Hopper-v5
algorithm:
  normalize_obs: true
  hidden_size: 256
  latent_size: 128
  value_support_size: 60
  reward_support_size: 10
  lstm_hidden_size: 128
arranger:
  capacity: 1000000
  min_size: 2000
  replay_ratio: 16
