# The exploration study's EpsGreedy: Naive (empty8x8_muzero.yaml) where collectors play a uniformly random
# action instead of the search's with probability epsilon, falling linearly from 1 to 0.05 over a collector's
# first 10,000 env steps (LightZero's schedule, 1 to 0.05, scaled to the study's 50,000-step budget).
base: empty8x8_muzero.yaml
run:
  name: minigrid-empty8x8-eps-greedy
algorithm:
  epsilon: 0.05
  epsilon_decay_steps: 10000
