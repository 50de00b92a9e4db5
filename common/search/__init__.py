"""Batched tree search. `search` is the implementation the services use.

Until the compiled core lands (issue 3), the plain Python reference is the implementation.
"""

from zenzero.search.reference import search
from zenzero.search.types import SearchParams, SearchResult, dirichlet_noise, sample_actions, visit_policy

IMPLEMENTATION = "python reference"

__all__ = ["search", "SearchParams", "SearchResult", "dirichlet_noise", "sample_actions", "visit_policy",
           "IMPLEMENTATION"]
