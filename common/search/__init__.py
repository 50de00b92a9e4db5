"""Batched tree search for every variant: one C++ core (`_core`), its Python twin (`reference`), and
the loops that join them to a model or a simulator (`loops`)."""

from zenzero.search.loops import alphazero_search, mix_noise, muzero_search, sampled_search, stochastic_search
from zenzero.search.sampling import DiscreteSampler, FactoredSampler, GaussianSampler
from zenzero.search.trees import SearchTrees, default_implementation
from zenzero.search.types import SearchParams, SearchResult, dirichlet_noise, sample_actions, visit_policy

__all__ = ["DiscreteSampler", "FactoredSampler", "GaussianSampler", "muzero_search", "sampled_search",
           "stochastic_search", "alphazero_search", "mix_noise", "SearchTrees", "default_implementation",
           "SearchParams", "SearchResult", "dirichlet_noise", "sample_actions", "visit_policy"]
