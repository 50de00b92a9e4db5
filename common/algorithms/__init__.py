"""The table of algorithms: every variant of the family in one entry (acme's builder, in miniature).

An entry says how its variant searches (the `SearchPolicy` class of `zenzero.acting.policies` it acts
with), what its data carry (search policies over the actions, or over K sampled actions that travel with
them), how it trains (its unroll and its loss terms beyond the common ones, `zenzero.learning.losses`),
what it needs of a network (the capabilities of `zenzero.models.protocol`) and its config rules.
`algorithm.search` names an entry, and nothing else in the package reads that name: the services, the
trainer, the networks and the launcher's checks read the entry, through the builders below.

A new variant is its policy (a class with `of(params, algo, action)` and `__call__(model, obs, rng,
temperature) -> Decision`) and one line in ALGORITHMS; docs/extending.md adds one.
"""

from zenzero.algorithms.table import (
    ALGORITHMS,
    Algorithm,
    algorithm_of,
    check_algorithm,
    data_spec,
    make_agent,
    make_trainer,
)

__all__ = ["ALGORITHMS", "Algorithm", "algorithm_of", "check_algorithm", "data_spec", "make_agent", "make_trainer"]
