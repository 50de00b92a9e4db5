# MuZero w/ SSL on Atari Pong: pong_muzero.yaml with EfficientZero's consistency loss (weight 2, projection
# 256 as EfficientZero's) and its image augmentation (random shifts of up to 4 pixels, intensity).
base: pong_muzero.yaml
run:
  name: atari-pong-muzero-ssl
algorithm:
  consistency_loss_weight: 2.0
  projection_size: 256
  augmentation: [shift, intensity]
