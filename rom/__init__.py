"""Poppet-valve workbench: the physics (full model, equilibrium, linearization, the paper's ROM),
the simulators, the metrics and the design-query face (`Workbench`).

`import rom` pulls in numpy, scipy, pandas and numba (the compiled kernels), not torch, optuna
or dask. Every error raised on purpose derives from `rom.WorkbenchError`."""
from rom.design import Design, InvalidDesignError
from rom.equilibrium import equilibrium
from rom.errors import WorkbenchError
from rom.evaluation import evaluate
from rom.linear import linear_stability, paper_rom
from rom.simulate import simulate
from rom.workbench import Workbench

__all__ = ["Design", "InvalidDesignError", "WorkbenchError", "equilibrium", "evaluate",
           "linear_stability", "paper_rom", "simulate", "Workbench"]
