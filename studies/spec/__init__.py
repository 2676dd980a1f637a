"""The valve's function as a specification (docs/physics.md §6; [spec] of the config): the
regulation band, stroke reserve, cracking pressure and opening transient a design must hold,
resolved on a reference design, checked on the exact equilibrium (static) and the physics
(transient), drawn as a datasheet."""

from studies.spec.check import static_check, static_constraints, transient_check
from studies.spec.config import SpecConfig
from studies.spec.limits import SpecLimits, resolve

__all__ = ["SpecConfig", "SpecLimits", "resolve", "static_check", "static_constraints",
           "transient_check"]
