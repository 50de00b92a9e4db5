# MuZero on CartPole-v0: the paper's MuZero defaults where they apply to a vector observation.
# Changed for CartPole, and why:
# - supports of 25 (value) and 5 (reward) instead of 300: after the value transform a CartPole return
#   of 200 is about 13.3 and a reward of 1 about 0.42, so 300 bins on each side would be almost all empty;
# - replay capacity 100k transitions and sampling from 1,000 stored positions on: a run is 10-50k steps;
# - the temperature schedule is counted in learner steps of this short run (paper: 500k / 750k).
run:
  name: cartpole-muzero
  goal_return: 195.0      # CartPole-v0 is solved at a mean return of 195 over 100 episodes; we evaluate 20
  max_wall_s: 3600
  collectors: 2
env:
  id: CartPole-v0
algorithm:
  network: mlp            # vector observations (resnet: images and board planes)
  search: muzero          # pUCT; gumbel, sampled, stochastic and alphazero are the other loops
  value_bootstrap: stored # n-step targets bootstrap from stored search values (target: a target network)
  hidden_size: 128
  latent_size: 64
  value_support_size: 25
  reward_support_size: 5
  discount: 0.997
  unroll_steps: 5
  td_steps: 5
  num_simulations: 50
  pb_c_init: 1.25
  pb_c_base: 19652
  dirichlet_alpha: 0.3
  dirichlet_weight: 0.25
  temperature_schedule: [[0, 1.0], [2000, 0.5], [4000, 0.25]]
  value_loss_weight: 0.25
collector:
  num_envs: 8
  segment_length: 200
arranger:
  capacity: 100000
  min_size: 1000
learner:
  batch_size: 256
  learning_rate: 0.003
  weight_decay: 0.0001
  grad_clip: 10.0
  publish_interval: 50
evaluator:
  episodes: 20
