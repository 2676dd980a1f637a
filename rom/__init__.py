"""Poppet-valve workbench: the physics (full model, equilibrium, linearization, the paper's ROM),
the simulators, the metrics, the surrogate classes queries load, and the public face.

`import rom` pulls in numpy, scipy, pandas and numba (the compiled kernels), not torch, optuna
or dask. Every error raised on purpose derives from `rom.WorkbenchError`.

Floors, bottom up: the base (errors, artifacts, console, status, config); `rom.physics` (the
model on batched SI parameters, its compiled copy in rom.physics.compiled); `rom.solvers`
(reference and fast integrators); the face (design, batch, evaluation, schema, simulate,
transient, queries); `rom.surrogate` (features, estimators, registry read side). `Workbench`
lives above (studies.workbench) and is re-exported here lazily."""
from typing import Any

from rom.artifacts import package_version
from rom.design import Design, InvalidDesignError
from rom.errors import WorkbenchError
from rom.evaluation import evaluate
from rom.export import export_fmu
from rom.queries import equilibrium, linear_stability, paper_rom
from rom.schema import describe_outputs
from rom.simulate import simulate

__version__ = package_version()


def __getattr__(name: str) -> Any:
    """`rom.Workbench`: the facade lives above rom (studies.workbench), which it composes;
    this is the one lazy re-export that keeps `from rom import Workbench` working."""
    if name == "Workbench":
        from studies.workbench import Workbench

        return Workbench
    raise AttributeError(f"module 'rom' has no attribute {name!r}")

__all__ = ["Design", "InvalidDesignError", "WorkbenchError", "__version__", "describe_outputs",
           "equilibrium", "evaluate", "export_fmu", "linear_stability", "paper_rom", "simulate",
           "Workbench"]
