# EfficientZero on MinAtar Breakout: breakout_muzero_ssl.yaml with the value prefix (an LSTM of 64 over the
# unroll, reset every 5 steps, EfficientZero's horizon). The off-policy correction stays off: EfficientZero
# ties its age scale to the run's budget (0.3 x 100k env steps on Atari); set
# algorithm.off_policy_correction_age to 0.3 x the env steps you plan to collect to turn it on.
# Reanalyze as EfficientZero does (its training script's --revisit_policy_search_rate 0.99): the policy
# targets of 99% of each batch's positions searched again by reanalyzer processes, with the collectors' root
# noise, the learner waiting for them (arranger.reanalyze_wait). EfficientZero searches with its target
# model; here with the newest published weights (at most learner.publish_interval steps old). Value
# targets: from the target network with value_bootstrap target (as EfficientZero's), else the workers'.
base: breakout_muzero_ssl.yaml
run:
  name: minatar-breakout-efficientzero
algorithm:
  value_prefix_horizon: 5
  lstm_hidden_size: 64
arranger:
  reanalyze_ratio: 0.99
