"""The design search: the problem under the functional spec (problem), the Optuna study or
grid sweep (study), the physics verification (verify), the search (runner.optimize), its
result (result), the outputs (report), the [search] settings (config)."""

from studies.search.config import Envelope, SearchConfig, search_config
from studies.search.result import SearchInfeasible, SearchResult
from studies.search.runner import optimize
from studies.search.study import SearchError
from studies.search.verify import verify_physics

__all__ = ["Envelope", "SearchConfig", "SearchError", "SearchInfeasible", "SearchResult",
           "optimize", "search_config", "verify_physics"]
