"""Engineering analyses of designs: `check` and `compare` over the operating envelope (the
physics), `stability_map` over any two parameters (exact ROM, surrogate or physics),
`sensitivity` (SALib on the surrogate), `spectrum` (the predicted 1/3-octave spectrum against
the simulated one) and `tolerance` (Monte Carlo yield on the surrogate,
verified by the physics). Each writes report.md, tables and plots under
$ARTIFACTS_DIR/analyses/<name>/ and returns an `AnalysisResult`."""

from training.analyses.common import AnalysisError, AnalysisResult
from training.analyses.envelope import check, compare
from training.analyses.maps import stability_map
from training.analyses.sensitivity import sensitivity
from training.analyses.spectrum import spectrum
from training.analyses.tolerance import tolerance, tolerance_table

__all__ = ["AnalysisError", "AnalysisResult", "check", "compare", "sensitivity",
           "spectrum", "stability_map", "tolerance", "tolerance_table"]
