# EfficientZero on Atari Seaquest: pong_efficientzero.yaml on another game.
# Reanalyze as EfficientZero does (its training script's --revisit_policy_search_rate 0.99): the policy
# targets of 99% of each batch's positions searched again by reanalyzer processes, with the collectors' root
# noise, the learner waiting for them (arranger.reanalyze_wait). EfficientZero searches with its target
# model; here with the newest published weights (at most learner.publish_interval steps old). Value
# targets: from the target network with value_bootstrap target (as EfficientZero's), else the workers'.
base: pong_efficientzero.yaml
run:
  name: atari-seaquest-efficientzero
  goal_return: 1.0e+9  # no goal: the run stops at learner.max_steps (100k) or run.max_wall_s
env:
  id: ALE/Seaquest-v5
arranger:
  reanalyze_ratio: 0.99
