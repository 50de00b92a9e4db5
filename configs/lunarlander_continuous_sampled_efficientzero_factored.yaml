# Sampled EfficientZero on LunarLanderContinuous-v3 with a factored policy head: each of the 2 dimensions cut
# into 7 evenly spaced values in [-1, 1] (env.action_bins; the paper's 7 bins for this env), 49 joint
# actions of which K = 20 are sampled at each node. Otherwise its Gaussian twin,
# lunarlander_continuous_sampled_efficientzero.yaml: the comparison of the paper's observation O6.
base: lunarlander_continuous_sampled_efficientzero.yaml
run:
  name: lunarlander-continuous-sampled-efficientzero-factored
env:
  action_bins: 7
