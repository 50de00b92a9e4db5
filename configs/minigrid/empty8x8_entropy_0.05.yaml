# The exploration study's PolicyEntropyRegularization-0.05: Naive (empty8x8_muzero.yaml) with a policy entropy
# bonus of weight 0.05 in the loss.
base: empty8x8_muzero.yaml
run:
  name: minigrid-empty8x8-entropy-0.05
algorithm:
  entropy_loss_weight: 0.05
