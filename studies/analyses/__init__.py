"""Engineering analyses of designs: `check` and `compare` over the operating envelope (the
physics), `stability_map` over any two parameters (exact ROM, surrogate or physics),
`sensitivity` (SALib on the surrogate), `spectrum` (the predicted 1/3-octave spectrum against
the simulated one) and `tolerance` (Monte Carlo yield on the surrogate,
verified by the physics). Each writes report.md, tables and plots under
$ARTIFACTS_DIR/analyses/<name>/ and returns an `AnalysisResult`."""

from studies.analyses.common import AnalysisError, AnalysisResult
from studies.analyses.envelope import check, compare
from studies.analyses.maps import stability_map
from studies.analyses.sensitivity import sensitivity
from studies.analyses.spectrum import spectrum
from studies.analyses.tolerance import tolerance, tolerance_table

__all__ = ["AnalysisError", "AnalysisResult", "check", "compare", "sensitivity",
           "spectrum", "stability_map", "tolerance", "tolerance_table"]
