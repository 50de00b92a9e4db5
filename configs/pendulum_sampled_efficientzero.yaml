# Sampled EfficientZero on Pendulum-v1 (1 continuous action in [-2, 2], 3 observations, 200 steps an
# episode): a tanh-squashed Gaussian policy head, K = 20 actions sampled at each node. Values, and where
# they come from:
# - the LightZero paper's continuous-control settings (its hyperparameter table for Sampled EfficientZero):
#   K 20, 50 simulations, policy entropy weight 0.005, gradient clip 0.5, Adam at 0.003, batch 256,
#   discount 0.997, unroll 5, TD 5, consistency loss 2, value prefix reset every 5 steps;
# - supports of 50 (value) and 10 (value prefix): after the value transform, discounted returns to about
#   -2,400 (200 steps of at worst -16.3) and 5-step prefixes to about -82;
# - goal -250 (issue 12's bar; LightZero's published curve reaches about -120 by 400k env steps);
# - a replay ratio of 64 and value targets from a target network (what made the CartPole configs sample
#   efficient, bench/RESULTS.md).
# configs/pendulum_sampled_efficientzero_factored.yaml is the same with 11 bins per dimension instead.
# Reanalyze as EfficientZero does (its training script's --revisit_policy_search_rate 0.99): the policy
# targets of 99% of each batch's positions searched again by reanalyzer processes, with the collectors' root
# noise, the learner waiting for them (arranger.reanalyze_wait). EfficientZero searches with its target
# model; here with the newest published weights (at most learner.publish_interval steps old). Value
# targets: from the target network with value_bootstrap target (as EfficientZero's), else the workers'.
run:
  name: pendulum-sampled-efficientzero
  goal_return: -250.0
  max_wall_s: 7200
  collectors: 1
env:
  id: Pendulum-v1
algorithm:
  network: mlp
  hidden_size: 128
  latent_size: 64
  value_support_size: 50
  reward_support_size: 10
  discount: 0.997
  unroll_steps: 5
  td_steps: 5
  value_bootstrap: target
  search: sampled
  num_sampled_actions: 20
  num_simulations: 50
  entropy_loss_weight: 0.005
  consistency_loss_weight: 2.0
  value_prefix_horizon: 5
  lstm_hidden_size: 64
  temperature_schedule: [[0, 1.0]]
collector:
  num_envs: 8
  segment_length: 200
arranger:
  reanalyze_ratio: 0.99
  capacity: 200000
  min_size: 2000
  replay_ratio: 64
learner:
  batch_size: 256
  learning_rate: 0.003
  grad_clip: 0.5
  publish_interval: 100
evaluator:
  episodes: 8
