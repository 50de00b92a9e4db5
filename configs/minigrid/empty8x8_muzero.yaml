# MuZero with SSL on MiniGrid-Empty-8x8: the "Naive" strategy of the LightZero paper's exploration study (visit-count
# temperature on the paper's schedule and root Dirichlet noise, nothing else). The other strategies of the
# study are this config with one switch changed (base: this file):
#   empty8x8_naive_double_simulation.yaml   100 simulations instead of 50
#   empty8x8_fixed_temperature.yaml         temperature 1 throughout
#   empty8x8_entropy_0.05.yaml, _0.005      a policy entropy bonus of that weight
#   empty8x8_eps_greedy.yaml                epsilon-greedy over the search's action
#   empty8x8_intrinsic.yaml                 RND curiosity (IntrinsicExploration)
# Values, and where they come from:
# - the agent's 7x7 view one-hot encoded (env.minigrid_obs symbolic, [24, 7, 7]) into the MLP; episodes of at
#   most 300 steps (the paper's); the reward is MiniGrid's, 1 - 0.9 * steps / 300 on reaching the goal;
# - the paper's MiniGrid settings where they fit two cores: 50 simulations, unroll 5, TD 5, batch 256, Adam at
#   0.003; supports of 5 (a return of 1 is 0.41 after the value transform);
# - the three actions Empty uses (left, right, forward; env.minigrid_actions masks pickup, drop, toggle and
#   done, which change nothing here) and discount 0.97, not the paper's seven and 0.997: with 0.997 a move
#   that changes nothing costs its state 0.6% of its value, less than the model's errors, so the greedy agent
#   came to replay such a move for ever in one state (the top-right corner facing the wall), and a value
#   inflated there decays by 1.5% a target-network refresh; at 0.97 it costs 3.3% and decays by 14%. Each
#   switch alone reached a greedy 0.9 in some runs that failed without it, not in others; the two together
#   on seeds 2 and 3 of IntrinsicExploration, which had failed with every earlier config (bench/RESULTS.md,
#   "Three actions and discount 0.97");
# - value targets bootstrapped from a target network (value_bootstrap: target): stored search values of the
#   untrained network (about -2) would otherwise stay in the replay as targets long after it has learned;
# - the heads' last layers start at zero (zero_init_heads, LightZero's default): an untrained network then
#   predicts reward 0, value 0 and a uniform policy, where a random one can prefer one action (seed 1 turned
#   left on the spot for 50,000 env steps and never saw a reward; bench/RESULTS.md, "Exploration on MiniGrid");
# - MuZero with SSL: EfficientZero's consistency loss at weight 2, as the paper's exploration study (MuZero
#   w/ SSL) and LightZero's MiniGrid RND config; without it the dynamics learned to ignore the action (the
#   value predicted after left, right and forward within 0.01-0.09 where the real next observations' differed
#   by up to 0.5; bench/probes/minigrid_values.py), so that search could not tell the moves apart: IntrinsicExploration
#   reached 0.9 on none of 3 seeds without it, on 2 of 3 with it (bench/RESULTS.md, "Why the runs lose the goal");
# - a replay ratio of 16 (one learner step per 16 env steps), so that strategies compare at equal env steps;
#   the temperature schedule over the 3,000 learner steps of the study's budget (50,000 env steps);
# - goal: a mean eval return of 0.9 (the issue's bar; the shortest path scores 0.967).
run:
  name: minigrid-empty8x8-muzero
  goal_return: 0.9
  max_wall_s: 3600
  collectors: 1
env:
  id: MiniGrid-Empty-8x8-v0
  kwargs: {max_steps: 300}
  minigrid_obs: symbolic
  minigrid_actions: [left, right, forward]
algorithm:
  network: mlp
  hidden_size: 128
  latent_size: 64
  value_support_size: 5
  reward_support_size: 5
  discount: 0.97
  unroll_steps: 5
  td_steps: 5
  value_bootstrap: target
  consistency_loss_weight: 2.0
  zero_init_heads: true
  num_simulations: 50
  temperature_decay_steps: 3000
collector:
  num_envs: 8
  segment_length: 100
arranger:
  capacity: 100000
  min_size: 1000
  replay_ratio: 16
learner:
  batch_size: 256
  learning_rate: 0.003
  publish_interval: 50
evaluator:
  episodes: 4
