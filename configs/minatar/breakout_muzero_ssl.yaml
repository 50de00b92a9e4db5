# MuZero w/ SSL on MinAtar Breakout: breakout_muzero.yaml with EfficientZero's consistency loss (weight 2, the
# paper's). No image augmentation: a shift of up to 4 pixels (EfficientZero's, on 96x96 frames) would move a
# 10x10 MinAtar frame by 40% of its size.
base: breakout_muzero.yaml
run:
  name: minatar-breakout-muzero-ssl
algorithm:
  consistency_loss_weight: 2.0
  projection_size: 64
