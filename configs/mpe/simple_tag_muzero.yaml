# MuZero on MPE simple_tag (mpe2.simple_tag_v4; `multiagent` extra), the competitive world: 3 slower
# adversaries chase 1 faster good agent around 2 obstacles, episodes of 25 steps (truncated). Each
# collision gives every adversary +10 and the good agent -10; the good agent also pays for leaving the
# arena. Independent learning: all four agents share one network and search on their own, each treating
# the others (its team mates and its opponents) as part of its environment; both sides learn at once.
# Values, and why:
# - observations: adversaries see 16 numbers, the good agent 14, padded to 16, and each agent's id appended
#   (env.agent_id: one network plays both roles, so it must know which it plays);
# - difference rewards (env.training_reward): the env pays every adversary +10 for any adversary's catch,
#   so an adversary's own chase hardly shows in its reward; each trains on its own catches instead (the
#   good agent's reward is its own already); the evaluator reports the env's rewards;
# - supports of 20 (value) and 15 (reward): returns of up to about +-150 and 5-step sums of up to about +-150
#   after the value transform;
# - discount 0.97, as simple_spread (episodes cut after 25 steps with no clock in the observation);
# - the evaluator reports each side (eval_team_return_adversary, eval_team_return_agent), each side with
#   the agent against random opponents (eval_vs_random_team_return_<side>: both sides improve at once in
#   self-play, so their self-play returns alone can hide that both learn), and the random policy's returns
#   once on the same episodes.
run:
  name: mpe-simple-tag-muzero
  goal_return: null    # no goal: the run stops at run.max_wall_s
  max_wall_s: 3600
  collectors: 2
env:
  id: mpe2.simple_tag_v4
  kwargs: {num_good: 1, num_adversaries: 3, num_obstacles: 2, max_cycles: 25, continuous_actions: false}
  agent_id: true
  training_reward: difference
algorithm:
  network: mlp
  hidden_size: 128
  latent_size: 64
  value_support_size: 20
  reward_support_size: 15
  discount: 0.97
  unroll_steps: 5
  td_steps: 5
  value_bootstrap: target
  num_simulations: 25
  temperature_decay_steps: 6000
collector:
  num_envs: 8
  segment_length: 25
arranger:
  capacity: 200000
  min_size: 2000
  replay_ratio: 8
learner:
  batch_size: 256
  learning_rate: 0.003
  publish_interval: 50
evaluator:
  episodes: 20
  baselines: [random]
  versus: [random]        # each side also against random opponents: its learning against a fixed opponent
