# MuZero on Atari Pong from pixels: the base of every Atari config here (the other games and variants say
# only how they differ). Values, and where they come from:
# - ALE v5 with sticky actions off (repeat_action_probability 0, the MuZero/EfficientZero papers'
#   NoFrameskip-v4 setting), 4 frames skipped (max-pooled) and 4 stacked, grey, resized to 64x64 (LightZero's
#   Atari configs; MuZero and EfficientZero use 96: --set env.screen_size=96), up to 30 no-ops at the start,
#   rewards clipped to their sign and a lost life ending the training episode (the evaluator plays whole
#   games and reports raw scores);
# - the conv ResNet at EfficientZero's size: 64 channels, one block per function, 16-fold downsampling
#   (64x64 -> 4x4); the paper's supports of 300 (LightZero's Atari table) and discount 0.997, unroll 5,
#   TD 5, 50 simulations, segments of 400;
# - the Atari 100k budget: replay ratio 256 (one learner step of 256 positions per env step collected, as
#   EfficientZero's 100k steps on 100k env steps) and learner.max_steps 100,000; temperature 1, 0.5 and
#   0.25 at 50% and 75% of it; a replay of 100k positions holds the whole budget (stacked 64x64 frames:
#   3.3 GB, the replay keeping twice its capacity in rows);
# - value targets from a target network (bench/RESULTS.md: what made the CartPole configs reach their goal
#   on every seed).
run:
  name: atari-pong-muzero
  goal_return: 20.0
  max_wall_s: 86400
  collectors: 1
env:
  id: ALE/Pong-v5
  kwargs: {repeat_action_probability: 0.0}
  frame_stack: 4
  frame_skip: 4
  screen_size: 64
  grayscale: true
  noop_max: 30
  clip_rewards: true
  episode_life: true
algorithm:
  network: resnet
  downsample: true
  channels: 64
  res_blocks: 1
  head_channels: 16
  hidden_size: 128
  value_support_size: 300
  reward_support_size: 300
  discount: 0.997
  unroll_steps: 5
  td_steps: 5
  value_bootstrap: target
  num_simulations: 50
  temperature_schedule: [[0, 1.0], [50000, 0.5], [75000, 0.25]]
collector:
  num_envs: 8
  segment_length: 400
arranger:
  capacity: 100000
  min_size: 2000
  replay_ratio: 256
learner:
  batch_size: 256
  learning_rate: 0.003
  max_steps: 100000
  publish_interval: 100
evaluator:
  episodes: 3
