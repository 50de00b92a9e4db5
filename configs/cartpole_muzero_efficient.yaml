# MuZero w/ SSL on CartPole-v0 for few env steps: configs/cartpole_muzero.yaml with a replay ratio and
# EfficientZero's consistency loss. Use it when env steps are what costs (a real robot, a slow simulator);
# use cartpole_muzero.yaml when they are cheap and wall-clock time is what counts. Differences from
# cartpole_muzero.yaml, and why (measurements in bench/RESULTS.md, "Sample efficiency"):
# - arranger.replay_ratio 256: the learner trains on 256 sampled positions (one batch) per env step
#   collected; the limiter pauses the collectors while the learner is behind. On a seed that plateaued at 64,
#   the goal's weights were trained on 5,312 env steps at 64, 3,080 at 128 and 1,408 at 256 (LightZero's
#   shipped config makes 100 updates of 256 per collect of 8 episodes: 55 to 90 per env step);
# - algorithm.consistency_loss_weight 2: the dynamics learn to predict the next observation's latent (the
#   paper's MuZero w/ SSL; LightZero's CartPole config has it on too);
# - arranger.min_size 256: training starts after one batch of env steps, not a thousand;
# - one collector of 8 envs, segments of 50 steps: fewer env steps collected and not yet sent, so that the
#   collectors run ahead of the learner by little.
# - algorithm.value_bootstrap target: value targets bootstrap from a target network refreshed every 100
#   learner steps (LightZero's choice), not from the search values stored at collection. At this replay
#   ratio a position is trained on many times while its stored bootstrap stays as collected; on the two
#   seeds (1, 3) where stored bootstraps plateaued, target bootstraps reached the goal with weights trained
#   on 1,256 and 1,480 env steps (the fast config keeps stored values: at a replay ratio of 64 they did
#   better).
run:
  name: cartpole-muzero-efficient
  goal_return: 195.0
  max_wall_s: 3600
  collectors: 1
env:
  id: CartPole-v0
algorithm:
  consistency_loss_weight: 2.0
  network: mlp
  search: muzero
  value_bootstrap: target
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
  segment_length: 50
arranger:
  capacity: 100000
  min_size: 256
  replay_ratio: 256
learner:
  batch_size: 256
  learning_rate: 0.003
  weight_decay: 0.0001
  grad_clip: 10.0
  publish_interval: 50
evaluator:
  episodes: 20
