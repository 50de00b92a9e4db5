# EfficientZero on CartPole-v0: the sample-efficient MuZero w/ SSL config (cartpole_muzero_efficient.yaml:
# replay ratio 256, consistency loss 2, target-network bootstraps) with EfficientZero's value prefix.
# - algorithm.value_prefix_horizon 5: the reward head is an LSTM over the unroll predicting the sum of the
#   rewards since its last reset, reset every 5 steps (EfficientZero's Atari setting; LightZero's CartPole
#   EfficientZero config the same);
# - algorithm.lstm_hidden_size 64: the latent's size (EfficientZero's Atari LSTM is 512 over a 6x6x16 conv;
#   LightZero's CartPole config uses 128 over a latent of 128);
# - the off-policy correction stays off (algorithm.off_policy_correction_age 0): EfficientZero ties it to a
#   100k-step budget; a CartPole run reaches its goal in a few thousand env steps.
# Reanalyze as EfficientZero does (its training script's --revisit_policy_search_rate 0.99): the policy
# targets of 99% of each batch's positions searched again by reanalyzer processes, with the collectors' root
# noise, the learner waiting for them (arranger.reanalyze_wait). EfficientZero searches with its target
# model; here with the newest published weights (at most learner.publish_interval steps old). Value
# targets: from the target network with value_bootstrap target (as EfficientZero's), else the workers'.
base: cartpole_muzero_efficient.yaml
run:
  name: cartpole-efficientzero
algorithm:
  value_prefix_horizon: 5
  lstm_hidden_size: 64
arranger:
  reanalyze_ratio: 0.99
