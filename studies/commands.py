"""The `poppet` subcommands of the calibration and the explorer, declared as rom.console
Commands (entry points in pyproject.toml). Their modules are imported only when the command
runs or shows its help, so that other commands do not pay for Panel or emcee."""

from __future__ import annotations

import importlib

from rom.console import Command


def _lazy(module: str, attr: str):
    def call(*args, **kwargs):
        return getattr(importlib.import_module(module), attr)(*args, **kwargs)
    return call


CALIBRATE = Command(
    "calibrate", "fit the model's uncertain coefficients to a valve's rig data (MCMC, honest "
    "uncertainty, identifiability)", _lazy("studies.calibration.cli", "add_arguments"),
    _lazy("studies.calibration.cli", "run"))  # examples: the cli module's (default priors)

EXPLORE = Command(
    "explore", "the design explorer in the browser (http://127.0.0.1:PORT)",
    _lazy("studies.explorer.cli", "add_arguments"), _lazy("studies.explorer.cli", "run"),
    """examples:
  poppet explore                              # the champion of model 'default', port 5006
  poppet explore --design artifacts/search/<study>/recommended.toml
  poppet explore --model small --port 0 --no-browser   # a free port; prints the address""")
