# EfficientZero on MPE simple_spread: simple_spread_muzero.yaml with the consistency loss (weight 2) and the
# value prefix (an LSTM of 64 over the unroll, reset every 5 steps), EfficientZero's switches.
# Reanalyze as EfficientZero does (its training script's --revisit_policy_search_rate 0.99): the policy
# targets of 99% of each batch's positions searched again by reanalyzer processes, with the collectors' root
# noise, the learner waiting for them (arranger.reanalyze_wait). EfficientZero searches with its target
# model; here with the newest published weights (at most learner.publish_interval steps old). Value
# targets: from the target network with value_bootstrap target (as EfficientZero's), else the workers'.
base: simple_spread_muzero.yaml
run:
  name: mpe-simple-spread-efficientzero
algorithm:
  consistency_loss_weight: 2.0
  value_prefix_horizon: 5
  lstm_hidden_size: 64
arranger:
  reanalyze_ratio: 0.99
