# MuZero on MPE simple_spread (mpe2.simple_spread_v4; `multiagent` extra): 3 cooperative agents cover 3
# landmarks, episodes of 25 steps (truncated). Independent learning as in the LightZero paper: every
# agent treats the others as part of its environment, all three share one network, and each searches on its
# own (one row per agent in the collectors' and the evaluator's batched searches; one segment per agent).
# Values, and why:
# - observations: the 18 numbers of each agent (velocity, position, landmarks and the others relative to
#   it, their messages); no agent id: the three agents play the same role;
# - difference rewards (env.training_reward): the env pays all three agents the same team term, so one
#   agent's move changes its reward by a few percent of what the other two change; each agent trains on the
#   team term less what it would be without it (how much nearer it brings the team to the landmarks, its
#   collisions as before), which ranks its moves as the team term does without the others' noise; the
#   evaluator reports the env's rewards;
# - scalar value and reward heads trained by squared error (supports of 0) and a learning rate of 0.001:
#   an agent's moves differ in value by a few tenths on values of 0 to 15, and with categorical supports
#   (10 and 5) at 0.003 the model hardly ranked them (bench/spread_probe.py, retired; at commit 22005bd:
#   within-state correlation with Monte Carlo 0.02, against 0.38 with these; RESULTS, "Many agents");
# - epsilon-greedy collection, from 1 to 0.5 over each collector's first 10,000 env steps: without it the
#   searches settled on standing still (action 0 in 93% of the greedy agent's moves) and the replay then
#   held too few moves for the model to learn what they do; with a final epsilon of 0.2 the evaluations fell
#   back to random play's return once it had settled, with 0.5 they kept improving (RESULTS);
# - latents left unscaled (latent_scale: none), 10-step value targets bootstrapped from the collectors' search
#   values (stored) and the value loss at full weight: the moves' values differ by a few tenths, and with
#   latents min-max scaled to [0, 1] a network of MuZero's shape did not learn them from random play
#   (bench/spread_q_structures.py, retired; at commit 22005bd: its greedy agent -68.5 with the scaling, -50.5
#   without; a plain Q network -53.6); with these three the run reached half the gap in 14 minutes and ended
#   at 60% over its last 10 rounds after 40, where with the scaled latents and 5-step targets it ended at 35%
#   (RESULTS);
# - discount 0.97: the episode is cut after 25 steps and nothing in the observation says when, so the
#   value bootstraps across the cut as in an endless task, and a short horizon keeps that honest;
# - 25 simulations, 2 collectors of 8 envs (48 agents searched together), segments of one episode;
# - a replay ratio of 32 (LightZero's ptz_simple_spread: 100 updates of 256 per 8 episodes, about 40) and an
#   MLP of 256 (latent 128), as LightZero's (hidden [256, 256], latent 256);
# - the evaluator measures the random policy and the heuristic (each agent heads for the landmark that
#   the fewest other agents are nearest to) once on its 20 episodes: the issue's bar is half the gap.
run:
  name: mpe-simple-spread-muzero
  goal_return: null    # no goal: the run stops at run.max_wall_s
  max_wall_s: 3600
  collectors: 2
env:
  id: mpe2.simple_spread_v4
  kwargs: {N: 3, max_cycles: 25, continuous_actions: false}
  training_reward: difference
algorithm:
  network: mlp
  hidden_size: 256
  latent_size: 128
  latent_scale: none
  value_support_size: 0
  reward_support_size: 0
  value_loss_weight: 1.0
  discount: 0.97
  unroll_steps: 5
  td_steps: 10
  value_bootstrap: stored
  num_simulations: 25
  temperature_decay_steps: 6000
  epsilon: 0.5
  epsilon_decay_steps: 10000
collector:
  num_envs: 8
  segment_length: 25
arranger:
  capacity: 200000
  min_size: 2000
  replay_ratio: 32
learner:
  batch_size: 256
  learning_rate: 0.001
  publish_interval: 50
evaluator:
  episodes: 20
  baselines: [random, spread_heuristic]
