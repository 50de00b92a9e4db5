# The exploration study's IntrinsicExploration: Naive (empty8x8_muzero.yaml) with RND curiosity, the study's
# most sample-efficient strategy: the min-max normalised error of a predictor of a fixed random network of
# the next observation, weighed by 1/300, added to the reward and value targets (zenzero.learning.rnd).
base: empty8x8_muzero.yaml
run:
  name: minigrid-empty8x8-intrinsic
algorithm:
  rnd: true
  rnd_weight: 0.0033333
