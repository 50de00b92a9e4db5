# Gumbel MuZero on CartPole-v0 with few simulations: the fast MuZero config (cartpole_muzero.yaml) with
# Gumbel MuZero's search (Danihelka et al., 2022): sequential halving over the root's actions with Gumbel
# noise, and the improved policy (softmax of logits + sigma(completed Q)) as the policy target.
# - algorithm.num_simulations 5 (2 works too: `--set algorithm.num_simulations=2`): the regime where
#   Gumbel MuZero's policy improvement holds and pUCT's visit counts say little (the LightZero paper, O7);
# - algorithm.max_considered_actions 16 (the paper's), more than CartPole's 2 actions: every action is
#   considered; the Gumbel scale 1 when collecting, 0 in evaluation.
base: cartpole_muzero.yaml
run:
  name: cartpole-gumbel-muzero
algorithm:
  search: gumbel
  num_simulations: 5
  max_considered_actions: 16
  gumbel_scale: 1.0
