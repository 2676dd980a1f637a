"""Time integrators of the full model, one interface for both:

    integrate(p, y0, t0, t1, fs_hz, record_from=None) -> Run

`reference`: scipy `solve_ivp` (LSODA, analytic Jacobian, rtol 1e-7, max step 20 us), one
design at a time. `fast`: ROS34PW2, a third-order L-stable Rosenbrock W-method with free steps
per design and dense output (or, with stepping="ros2", the two-stage ROS2 on the output grid),
compiled with numba and parallel over the designs of a batch (rom.solvers.kernels).
A design that fails is flagged in `status`; the others go on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rom.errors import InvalidOptionError
from rom.solvers.fast import integrate_fast, refined_options
from rom.solvers.reference import integrate_reference
from rom.solvers.run import Run, rest_state, sample_times

INTEGRATORS: dict[str, Callable[..., Any]] = {"reference": integrate_reference,
                                             "fast": integrate_fast}


def integrator(method: str) -> Callable[..., Any]:
    """The integrator called `method` ("fast" or "reference").

    Parameters
    ----------
    method : {"fast", "reference"}
        The integrator's name, a key of `INTEGRATORS`.

    Returns
    -------
    callable
        `integrate_fast` or `integrate_reference`.

    Raises
    ------
    InvalidOptionError
        `method` is not one of them.

    Examples
    --------
    >>> from rom.solvers import integrator
    >>> integrator("reference").__name__
    'integrate_reference'
    """
    try:
        return INTEGRATORS[method]
    except (KeyError, TypeError):
        raise InvalidOptionError(f"method={method!r} is not one of {sorted(INTEGRATORS)}"
                                 ) from None


# What the caller of an integrator sets itself: not a solver option.
RESERVED = ("p", "y0", "t0", "t1", "fs_hz", "record_from", "profile")


def solver_options(method: str, options: object) -> dict[str, Any]:
    """`options` for integrator `method`, checked: a dict (or None) of its keyword arguments
    other than those the caller sets (RESERVED: record_from decides which samples a run
    keeps, so evaluate sets it); the values are checked by the integrator itself.

    Parameters
    ----------
    method : {"fast", "reference"}
        The integrator the options are for.
    options : dict or None
        Keyword arguments of that integrator; None is no options.

    Returns
    -------
    dict
        A copy of `options` (``{}`` for None).

    Raises
    ------
    InvalidOptionError
        An unknown method (when options are given), `options` not a dict, a key in RESERVED
        or a key that is not an option of the integrator.

    Examples
    --------
    >>> from rom.solvers import solver_options
    >>> solver_options("fast", {"tol": 1e-4})
    {'tol': 0.0001}
    >>> solver_options("reference", None)
    {}
    """
    import inspect

    if options is None:
        return {}
    if not isinstance(options, dict):
        raise InvalidOptionError(f"solver_options={options!r} must be a dict")
    valid = [k for k in inspect.signature(integrator(method)).parameters if k not in RESERVED]
    reserved = [k for k in options if k in RESERVED]
    if reserved:
        raise InvalidOptionError(f"solver_options {reserved} are set by the caller, not "
                                 "options (evaluate keeps the samples it needs itself: a "
                                 f"record_from there would cut its runs); valid: {valid}")
    bad = [k for k in options if k not in valid]
    if bad:
        raise InvalidOptionError(f"solver_options {bad} are not options of the {method!r} "
                                 f"integrator; valid: {valid}")
    return dict(options)


__all__ = ["INTEGRATORS", "Run", "integrate_fast", "integrate_reference", "integrator",
           "refined_options", "rest_state", "sample_times", "solver_options"]
