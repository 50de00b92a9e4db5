# MuZero on LunarLander-v3 (discrete: 4 actions, 8 observations; Box2D through gymnasium), the paper's Box2D
# column. Goal 200: the env's own solved threshold. Values, and where they come from:
# - supports of 30 (value) and 15 (reward): after the value transform returns of about +-1,000 and step
#   rewards (or 5-step value prefixes) of about +-250 (a crash or a landing is +-100);
# - the paper's MuZero defaults for discount (0.997), unroll (5), TD steps (5) and 50 simulations, batch 256,
#   Adam at 0.003 (LightZero's LunarLander config); a wider MLP than CartPole's (256 hidden, 128 latent);
# - two collectors of 8 envs and a replay ratio of 16: episodes of up to 1,000 steps, and a budget of a few
#   hundred thousand env steps within the hour on two cores;
# - value targets from a target network (bench/RESULTS.md, "Sample efficiency");
# - the temperature schedule is LightZero's shape (1.0, then 0.5 after half the budget, 0.25 after three
#   quarters) fitted to 100,000 env steps, i.e. 6,250 learner steps at replay ratio 16 and batch 256 (it counts
#   learner steps): LightZero's [[0, 1.0], [20000, 0.5], [40000, 0.25]] would first lower the temperature at
#   320,000 env steps. With it EfficientZero reached the goal in 95,144 and 117,864 env steps, where at
#   temperature 1 throughout it had not in 229,064 (bench/RESULTS.md, "LunarLander-v3 with EfficientZero").
run:
  name: lunarlander-muzero
  goal_return: 200.0
  max_wall_s: 7200
  collectors: 2
env:
  id: LunarLander-v3
algorithm:
  network: mlp
  hidden_size: 256
  latent_size: 128
  value_support_size: 30
  reward_support_size: 15
  discount: 0.997
  unroll_steps: 5
  td_steps: 5
  value_bootstrap: target
  num_simulations: 50
  temperature_schedule: [[0, 1.0], [3125, 0.5], [4688, 0.25]]
collector:
  num_envs: 8
  segment_length: 200
arranger:
  capacity: 1000000
  min_size: 2000
  replay_ratio: 16
learner:
  batch_size: 256
  learning_rate: 0.003
  publish_interval: 100
evaluator:
  episodes: 8
