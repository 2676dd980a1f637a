"""Dynamics beyond the linearization, for any valve type (rom.valves): Hopf points and
their criticality (hopf), periodic orbits by shooting with their Floquet multipliers and
their continuation in the flow (orbits), and the bifurcation diagram (diagram)."""

from rom.dynamics.diagram import Bifurcation, bifurcation

__all__ = ["Bifurcation", "bifurcation"]
