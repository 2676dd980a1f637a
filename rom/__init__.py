"""Poppet-valve workbench: the physics (full model, equilibrium, linearization, the paper's ROM),
the simulators, the metrics and the design-query face (`Workbench`).

`import rom` pulls in numpy, scipy, pandas and numba (the compiled kernels), not torch, optuna
or dask. Every error raised on purpose derives from `rom.WorkbenchError`.

Layout: the public face at the top (design, batch, evaluation, schema, workbench, paper,
artifacts); `rom.physics` (the model and its analyses), `rom.solvers` (reference and fast
integrators, numba kernels), `rom.surrogate` (features, estimators, registry read side)."""
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

from rom.design import Design, InvalidDesignError
from rom.errors import WorkbenchError
from rom.evaluation import evaluate
from rom.physics.equilibrium import equilibrium
from rom.physics.paper_rom import paper_rom
from rom.physics.stability import linear_stability
from rom.schema import describe_outputs
from rom.simulate import simulate
from rom.workbench import Workbench

try:
    __version__ = _version("poppet-workbench")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["Design", "InvalidDesignError", "WorkbenchError", "__version__", "describe_outputs",
           "equilibrium", "evaluate", "linear_stability", "paper_rom", "simulate", "Workbench"]
