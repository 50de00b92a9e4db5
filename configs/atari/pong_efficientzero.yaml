# EfficientZero on Atari Pong: pong_muzero_ssl.yaml with the value prefix (an LSTM of 512 over the reward
# head's 1x1 conv, reset every 5 steps: EfficientZero's) and the off-policy correction at EfficientZero's
# scale (one TD step less for every 30,000 rows of age: 0.3 x the 100k budget).
base: pong_muzero_ssl.yaml
run:
  name: atari-pong-efficientzero
algorithm:
  value_prefix_horizon: 5
  lstm_hidden_size: 512
  off_policy_correction_age: 30000
