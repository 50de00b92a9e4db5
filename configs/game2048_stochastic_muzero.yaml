# Stochastic MuZero on 2048 (our own env, env.id "2048": a 4x4 board, tiles 2 and 4 from chance with
# num_chances 2, 16 one-hot planes of the exponents, 4 moves). Values, and where they come from:
# - the LightZero paper's 2048 table for Stochastic MuZero: a chance space of 16 x 2 = 32 codes
#   (algorithm.num_chance_outcomes), a two-layer MLP chance encoder, discount 0.999, batch 512, segments of
#   200, TD 10, 100 simulations, no augmentation;
# - an MLP of 256 hidden and 128 latent over the flattened planes (256 inputs);
# - supports of 300 (value) and 100 (reward): after the value transform, discounted returns to about 70,000
#   and single rewards (the merged tiles of one move) to about 10,000;
# - a replay ratio of 16 and value targets from a target network;
# - the env's own chance outcomes as the codes (algorithm.true_chance_codes, LightZero's 2048 default; learned
#   codes, whose chance and commitment losses would then weigh 1, collapse to one code here);
# - a fixed collection temperature of 0.25 (our choice, measured: the paper's schedule is by learner step, and
#   a run of 90,000 env steps makes ~2,800 learner steps, so 1.0 throughout: its collectors then fell into
#   playing up and down, 628-977 at the end of four runs, while one run at 0.25 played a corner, 2,374);
# - the goal is out of reach: a run trains until run.max_wall_s; the evaluator's return is the game's score.
# configs/game2048_muzero.yaml is the same with MuZero's deterministic dynamics: the paper's observation O8.
# Measured (bench/RESULTS.md, O8): this config, one seed, 2,373.5 for its final weights at 90,064 env steps
# (random play 1,082, fixed move orders 686-2,662: bench/game2048_probe.py, retired; at commit 22005bd); MuZero
# at this temperature, one seed, 2,133.5 at 90,016 env steps (at the old schedule: 2,270 and 1,646).
run:
  name: game2048-stochastic-muzero
  goal_return: 1000000.0
  max_wall_s: 14400
  collectors: 1
env:
  id: "2048"
  kwargs: {num_chances: 2}
algorithm:
  network: mlp
  hidden_size: 256
  latent_size: 128
  value_support_size: 300
  reward_support_size: 100
  discount: 0.999
  unroll_steps: 5
  td_steps: 10
  value_bootstrap: target
  search: stochastic
  num_chance_outcomes: 32
  true_chance_codes: true
  num_simulations: 100
  temperature_schedule: [[0, 0.25]]
collector:
  num_envs: 8
  segment_length: 200
arranger:
  capacity: 1000000
  min_size: 2000
  replay_ratio: 16
learner:
  batch_size: 512
  learning_rate: 0.003
  publish_interval: 100
evaluator:
  episodes: 8
