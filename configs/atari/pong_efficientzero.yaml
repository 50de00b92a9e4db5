# EfficientZero on Atari Pong: pong_muzero_ssl.yaml with the value prefix (an LSTM of 512 over the reward
# head's 1x1 conv, reset every 5 steps: EfficientZero's) and the off-policy correction at EfficientZero's
# scale (one TD step less for every 30,000 rows of age: 0.3 x the 100k budget).
# Reanalyze as EfficientZero does (its training script's --revisit_policy_search_rate 0.99): the policy
# targets of 99% of each batch's positions searched again by reanalyzer processes, with the collectors' root
# noise, the learner waiting for them (arranger.reanalyze_wait). EfficientZero searches with its target
# model; here with the newest published weights (at most learner.publish_interval steps old). Value
# targets: from the target network with value_bootstrap target (as EfficientZero's), else the workers'.
base: pong_muzero_ssl.yaml
run:
  name: atari-pong-efficientzero
algorithm:
  value_prefix_horizon: 5
  lstm_hidden_size: 512
  off_policy_correction_age: 30000
arranger:
  reanalyze_ratio: 0.99
