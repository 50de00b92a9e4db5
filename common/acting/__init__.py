"""Acting with search: the agent (one search loop picked from config), game segments, reanalyze, and
evaluation episodes."""
