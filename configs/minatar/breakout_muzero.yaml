# MuZero on MinAtar Breakout (10x10 frames of 4 channels), the image suite that learns on two cores.
# Values, and where they come from:
# - the network is the conv ResNet without its 16-fold downsampling (frames of 10x10 keep their size), 16
#   channels and one block per function: the smallest EfficientZero-shaped network. 32 channels train at
#   0.56 steps/s of 256 on one core here, 16 at 1.40 (bench/RESULTS.md, "MinAtar Breakout");
# - frames unstacked (env.frame_stack 1): MinAtar's trail channel already shows the ball's motion, as in
#   MinAtar's own DQN baseline; MinAtar's sticky actions (0.1) and difficulty ramping kept;
# - value support 20 and reward support 5 (after the value transform: returns to about 400, value
#   prefixes to about 35), the paper's MuZero defaults for discount (0.997), unroll (5) and TD steps (5);
# - 25 simulations (the paper's Atari: 50), a replay ratio of 16 (LunarLander's, which reached its goal) and
#   value targets from a target network (what made the CartPole configs reach their goal on every seed);
# - the temperature schedule counts learner steps: at a replay ratio of 16 and batches of 256 a learner step
#   is 16 env steps, so 0.5 from 40,000 env steps and 0.25 from 60,000 (LightZero's shape fitted to a
#   budget of 100,000; breakout_efficientzero.yaml reached 10 with weights of 79,528 env steps, 94 minutes);
# - goal: a mean eval return of 10 (issue 10's bar; MinAtar's published DQN reaches about 15 after 5M
#   frames). Measured: bench/RESULTS.md, "MinAtar Breakout".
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
  channels: 16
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
  temperature_schedule: [[0, 1.0], [2500, 0.5], [3750, 0.25]]
collector:
  num_envs: 8
  segment_length: 200
arranger:
  capacity: 200000
  min_size: 1000
  replay_ratio: 16
learner:
  batch_size: 256
  learning_rate: 0.003
  publish_interval: 50
evaluator:
  episodes: 8
  min_interval_s: 120
