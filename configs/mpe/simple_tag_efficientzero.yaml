# EfficientZero on MPE simple_tag: simple_tag_muzero.yaml with the consistency loss (weight 2) and the value
# prefix (an LSTM of 64 over the unroll, reset every 5 steps), EfficientZero's switches.
base: simple_tag_muzero.yaml
run:
  name: mpe-simple-tag-efficientzero
algorithm:
  consistency_loss_weight: 2.0
  value_prefix_horizon: 5
  lstm_hidden_size: 64
