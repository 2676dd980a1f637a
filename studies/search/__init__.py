"""The design search: the problem on the surrogate (problem), the Optuna study (study), the
search and its physics verification (optimize), the outputs (report), the [search] settings
(config)."""

from studies.search.config import Envelope, SearchConfig, search_config
from studies.search.runner import SearchInfeasible, SearchResult, optimize, verify_physics
from studies.search.study import SearchError

__all__ = ["Envelope", "SearchConfig", "SearchError", "SearchInfeasible", "SearchResult",
           "optimize", "search_config", "verify_physics"]
