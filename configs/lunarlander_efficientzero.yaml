# EfficientZero on LunarLander-v3: lunarlander_muzero.yaml with the consistency loss (weight 2) and the value
# prefix (an LSTM of 128, reset every 5 steps). With algorithm.value_prefix_horizon=0 it is MuZero w/ SSL, the
# comparison of the paper's observation O3 (the value prefix gives no guarantee of better results).
# The temperature schedule is LightZero's shape (1.0, then 0.5 after half the budget, 0.25 after three
# quarters) fitted to 100,000 env steps, i.e. 6,250 learner steps at replay ratio 16 and batch 256: the base's
# [[0, 1.0], [20000, 0.5], [40000, 0.25]] is never lowered in a budget of a few hundred thousand env steps.
# With it, one run reached the goal (203.7, 8 episodes) with weights trained on 95,144 env steps, in 30 min
# beside other runs (bench/RESULTS.md, "LunarLander-v3 with EfficientZero").
base: lunarlander_muzero.yaml
run:
  name: lunarlander-efficientzero
algorithm:
  consistency_loss_weight: 2.0
  value_prefix_horizon: 5
  lstm_hidden_size: 128
  temperature_schedule: [[0, 1.0], [3125, 0.5], [4688, 0.25]]
