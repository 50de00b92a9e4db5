# EfficientZero on MinAtar Breakout: breakout_muzero_ssl.yaml with the value prefix (an LSTM of 64 over the
# unroll, reset every 5 steps, EfficientZero's horizon). The off-policy correction stays off: EfficientZero
# ties its age scale to the run's budget (0.3 x 100k env steps on Atari); set
# algorithm.off_policy_correction_age to 0.3 x the env steps you plan to collect to turn it on.
base: breakout_muzero_ssl.yaml
run:
  name: minatar-breakout-efficientzero
algorithm:
  value_prefix_horizon: 5
  lstm_hidden_size: 64
