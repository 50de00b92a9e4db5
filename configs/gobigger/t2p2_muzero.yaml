# MuZero on GoBigger T2P2 (gobigger/st_t2p2; `pip install --no-deps gobigger==0.2.1 && pip install easydict
# numexpr lz4 opencv-python-headless`): 2 teams of 2 players eat food, spores and smaller balls on a 64x64
# map for 3,600 frames (1,800 steps; the episode is cut there, every agent truncated). The LightZero paper's
# set-up: independent learning, all four players share one network and each searches on its own, treating
# its teammate and the opponents as part of its environment; both teams learn at once.
# Values, and why:
# - observations: each player's entity table [121, 18] (its own and global features, then its own, its
#   teammate's and the opponents' clones, food, spores and thorns, nearest first; zenzero.envs.gobigger)
#   read by the set network: one MLP per row, pooled per row type by mean and max, so no order or count of
#   balls is built in; no agent id: the four players play the same role;
# - actions: 27, 8 directions or none, each as a plain move, an eject or a split;
# - rewards: the team's score change / 100 (a food ball is +1), the same for both players of a team; random
#   players gain or lose up to about 55 in a step (a clone eaten) and end a game between about -150 and +130;
#   supports of 10 (reward: up to about +-120 after the value transform) and 20 (value: about +-430);
# - discount 0.99: the game is long (1,800 steps) but what a move wins (a clone eaten or lost) comes within
#   about 100 steps; the frames left are in the observation;
# - sized for a 2-core machine: 16 simulations, 1 collector of 2 envs (8 players searched together),
#   segments of 100 steps (a game is 18 of them per player), a hidden size of 64 (the row MLP runs on the
#   121 rows of every observation: a learner step of 128 positions unrolled 5 steps took 0.15 s on a busy
#   2-core machine), a replay of 20,000 positions (2 x 20,000 rows of 8.7 kB observations: 0.35 GB);
# - the evaluator plays 2 whole games (each team's return: eval_team_return_team0, _team1) and the random
#   policy once on the same games; no goal: the run stops at run.max_wall_s.
run:
  name: gobigger-t2p2-muzero
  goal_return: null    # no goal: the run stops at run.max_wall_s
  max_wall_s: 3600
  collectors: 1
env:
  id: gobigger/st_t2p2
  kwargs: {frame_limit: 3600}  # GoBigger's own T2P2 limit, in frames (2 a step); lower it for short runs
algorithm:
  network: set
  hidden_size: 64
  latent_size: 64
  value_support_size: 20
  reward_support_size: 10
  discount: 0.99
  unroll_steps: 5
  td_steps: 5
  value_bootstrap: target
  num_simulations: 16
  temperature_decay_steps: 6000
collector:
  num_envs: 2
  segment_length: 100
arranger:
  capacity: 20000
  min_size: 2000
  replay_ratio: 8
learner:
  batch_size: 128
  learning_rate: 0.003
  publish_interval: 50
evaluator:
  episodes: 2
  baselines: [random]
