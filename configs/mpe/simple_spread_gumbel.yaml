# Gumbel MuZero on MPE simple_spread: simple_spread_muzero.yaml with the Gumbel search (sequential halving
# over the 5 moves at the root, the policy target from the completed Q values instead of visit counts). With
# the same 25 simulations it measured ahead of pUCT here (RESULTS, "Many agents"), where the moves' values
# differ by a few tenths.
base: simple_spread_muzero.yaml
run:
  name: mpe-simple-spread-gumbel
algorithm:
  search: gumbel
