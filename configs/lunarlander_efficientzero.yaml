# EfficientZero on LunarLander-v3: lunarlander_muzero.yaml with the consistency loss (weight 2) and the value
# prefix (an LSTM of 128, reset every 5 steps). With algorithm.value_prefix_horizon=0 it is MuZero w/ SSL, the
# comparison of the paper's observation O3 (the value prefix gives no guarantee of better results).
# The temperature schedule is the base's, fitted to 100,000 env steps. With it, one run reached the goal
# (203.7, 8 episodes) with weights trained on 95,144 env steps, in 30 min beside other runs (bench/RESULTS.md,
# "LunarLander-v3 with EfficientZero").
# Reanalyze as EfficientZero does (its training script's --revisit_policy_search_rate 0.99): the policy
# targets of 99% of each batch's positions searched again by reanalyzer processes, with the collectors' root
# noise, the learner waiting for them (arranger.reanalyze_wait). EfficientZero searches with its target
# model; here with the newest published weights (at most learner.publish_interval steps old). Value
# targets: from the target network with value_bootstrap target (as EfficientZero's), else the workers'.
base: lunarlander_muzero.yaml
run:
  name: lunarlander-efficientzero
algorithm:
  consistency_loss_weight: 2.0
  value_prefix_horizon: 5
  lstm_hidden_size: 128
arranger:
  reanalyze_ratio: 0.99
