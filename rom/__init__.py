"""Poppet-valve workbench: the physics (full model, equilibrium, linearization, the paper's ROM),
the simulators, the metrics and the design-query face (`Workbench`)."""
from rom.design import Design, InvalidDesignError
from rom.equilibrium import equilibrium
from rom.linear import linear_stability, paper_rom

__all__ = ["Design", "InvalidDesignError", "equilibrium", "linear_stability", "paper_rom"]
