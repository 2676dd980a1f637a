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

import importlib

# Imported on first use (PEP 562): `poppet` builds every command's parser, and the calibrate
# command's must not pull emcee and scikit-learn into every other command.
_HOME = {"MODEL_ERROR": "core", "calibrate": "core",
         **dict.fromkeys(("DEFAULT_PARAMETERS", "DEFAULT_SPECS", "OFFSET", "Prior",
                          "PriorError", "parameter_table", "parse_prior"), "priors"),
         **dict.fromkeys(("CalibrationResult", "posterior_designs", "predictive_table",
                          "read_posterior"), "result")}
__all__ = sorted(_HOME)


def __getattr__(name: str):
    if name not in _HOME:
        raise AttributeError(f"module 'studies.calibration' has no attribute {name!r}")
    return getattr(importlib.import_module(f"studies.calibration.{_HOME[name]}"), name)
