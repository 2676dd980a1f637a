"""The design search: the problem on the surrogate (problem), the Optuna study (study), the
search and its physics verification (optimize), the outputs (report), the [search] settings
(config)."""

from training.search.config import Envelope, SearchConfig, search_config
from training.search.runner import SearchInfeasible, SearchResult, optimize, verify_physics
from training.search.study import SearchError

__all__ = ["Envelope", "SearchConfig", "SearchError", "SearchInfeasible", "SearchResult",
           "optimize", "search_config", "verify_physics"]
