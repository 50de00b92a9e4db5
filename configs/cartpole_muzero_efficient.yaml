# MuZero w/ SSL on CartPole-v0 for few env steps: configs/cartpole_muzero.yaml with a replay ratio,
# EfficientZero's consistency loss and target-network bootstraps. Use it when env steps are what costs (a
# real robot, a slow simulator); use cartpole_muzero.yaml when they are cheap and wall-clock time is what
# counts. Differences from cartpole_muzero.yaml, and why (measurements in bench/RESULTS.md, "Sample
# efficiency"):
# - arranger.replay_ratio 256: the learner trains on 256 sampled positions (one batch) per env step
#   collected; the limiter pauses the collectors while the learner is behind. On a seed that plateaued at 64,
#   the goal's weights were trained on 5,312 env steps at 64, 3,080 at 128 and 1,408 at 256 (LightZero's
#   shipped config makes 100 updates of 256 per collect of 8 episodes: 55 to 90 per env step);
# - algorithm.consistency_loss_weight 2: the dynamics learn to predict the next observation's latent (the
#   paper's MuZero w/ SSL; LightZero's CartPole config has it on too);
# - arranger.min_size 256: training starts after one batch of env steps, not a thousand;
# - one collector of 8 envs, segments of 50 steps: fewer env steps collected and not yet sent, so that the
#   collectors run ahead of the learner by little;
# - algorithm.value_bootstrap target: value targets bootstrap from a target network refreshed every 100
#   learner steps (LightZero's choice), not from the search values stored at collection. At this replay
#   ratio a position is trained on many times while its stored bootstrap stays as collected; on the two
#   seeds (1, 3) where stored bootstraps plateaued, target bootstraps reached the goal with weights trained
#   on 1,256 and 1,480 env steps (the fast config keeps stored values: at a replay ratio of 64 they did
#   better).
base: cartpole_muzero.yaml
run:
  name: cartpole-muzero-efficient
  collectors: 1
algorithm:
  consistency_loss_weight: 2.0
  value_bootstrap: target
collector:
  segment_length: 50
arranger:
  min_size: 256
  replay_ratio: 256
