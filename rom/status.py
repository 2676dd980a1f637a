"""The status codes of a run or an evaluated row, one table (as diffrax's RESULTS): a failed
design is a row with one of these codes and a message, never an exception for the batch."""

from __future__ import annotations

OK = "ok"
INVALID_DESIGN = "invalid_design"
NO_EQUILIBRIUM = "no_equilibrium"
DIVERGED = "diverged"
SOLVER_FAILED = "solver_failed"

STATUS: dict[str, str] = {
    OK: "the row was evaluated",
    INVALID_DESIGN: "a design value outside what the model accepts (the message names it)",
    NO_EQUILIBRIUM: "no opening balances the forces at the mean flow",
    DIVERGED: "the fast integrator produced a non-finite state",
    SOLVER_FAILED: "the reference integrator (LSODA) failed (its message is kept)",
}


def describe() -> str:
    """The codes and what each means, for the schema's documentation.

    Returns
    -------
    str
        "'code': meaning" for every status code, joined by '; '.

    Examples
    --------
    >>> from rom.status import describe
    >>> describe().split("; ")[0]
    "'ok': the row was evaluated"
    """
    return "; ".join(f"'{k}': {v}" for k, v in STATUS.items())


__all__ = ["OK", "INVALID_DESIGN", "NO_EQUILIBRIUM", "DIVERGED", "SOLVER_FAILED", "STATUS",
           "describe"]
