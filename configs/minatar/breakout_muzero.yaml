# MuZero on MinAtar Breakout (10x10 frames of 4 channels), the image suite that learns on two cores.
# Values, and where they come from:
# - the network is the conv ResNet without its 16-fold downsampling (frames of 10x10 keep their size), 32
#   channels and one block per function: the smallest EfficientZero-shaped network, sized for two cores;
# - frames unstacked (env.frame_stack 1): MinAtar's trail channel already shows the ball's motion, as in
#   MinAtar's own DQN baseline; MinAtar's sticky actions (0.1) and difficulty ramping kept;
# - value support 20 and reward support 5 (after the value transform: returns to about 400, value
#   prefixes to about 35), the paper's MuZero defaults for discount (0.997), unroll (5) and TD steps (5);
# - 25 simulations (the paper's Atari: 50), a replay ratio of 64 and value targets from a target network
#   (what made the CartPole configs reach their goal on every seed, bench/RESULTS.md): a budget that
#   collects about 10 env steps/s on two cores;
# - goal: a mean eval return of 10 (issue 10's bar; MinAtar's published DQN reaches about 15 after 5M
#   frames).
run:
  name: minatar-breakout-muzero
  goal_return: 10.0
  max_wall_s: 14400
  collectors: 1
env:
  id: MinAtar/breakout
  frame_stack: 1
algorithm:
  network: resnet
  downsample: false
  channels: 32
  res_blocks: 1
  head_channels: 8
  hidden_size: 64
  value_support_size: 20
  reward_support_size: 5
  discount: 0.997
  unroll_steps: 5
  td_steps: 5
  value_bootstrap: target
  num_simulations: 25
  temperature_schedule: [[0, 1.0], [50000, 0.5], [75000, 0.25]]
collector:
  num_envs: 8
  segment_length: 200
arranger:
  capacity: 200000
  min_size: 1000
  replay_ratio: 64
learner:
  batch_size: 256
  learning_rate: 0.003
  publish_interval: 50
evaluator:
  episodes: 8
