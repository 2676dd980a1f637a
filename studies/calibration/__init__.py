"""Calibration to measurements: fit a valve model's uncertain coefficients (discharge and
orifice coefficients, jet force coefficient, bulk modulus, entrained air, Coulomb friction)
and the SPL level offset to rig data (studies.measurements), with a posterior by MCMC on a
local surrogate of the physics, checked against the physics; see docs/calibration.md.

    from studies.calibration import calibrate, posterior_designs
    res = calibrate("rig.csv", base="valve.toml", name="my-valve")
    res.summary            # mean, sd, 1/5/50/95/99 %, posterior/prior width ratio, ESS, R-hat
    res.identifiability["sentences"]
    rows = posterior_designs(res.samples, "valve.toml", n=200)   # for the physics
"""

from studies.calibration.core import MODEL_ERROR, calibrate
from studies.calibration.priors import (
    DEFAULT_PARAMETERS,
    DEFAULT_SPECS,
    OFFSET,
    Prior,
    PriorError,
    parameter_table,
    parse_prior,
)
from studies.calibration.result import (
    CalibrationResult,
    posterior_designs,
    predictive_table,
    read_posterior,
)

__all__ = ["DEFAULT_PARAMETERS", "DEFAULT_SPECS", "MODEL_ERROR", "OFFSET", "CalibrationResult",
           "Prior", "PriorError", "calibrate", "parameter_table", "parse_prior",
           "posterior_designs", "predictive_table", "read_posterior"]
