# Sampled EfficientZero on Pendulum-v1 with a factored policy head: the action's one dimension cut into 11
# evenly spaced values in [-2, 2] (env.action_bins, the paper's 11 bins), K = 20 samples of those bins at
# each node (so the search sees at most 11 distinct actions). Otherwise pendulum_sampled_efficientzero.yaml,
# its Gaussian twin: the comparison of the paper's observation O6 (bench/studies/study.py).
base: pendulum_sampled_efficientzero.yaml
run:
  name: pendulum-sampled-efficientzero-factored
env:
  action_bins: 11
