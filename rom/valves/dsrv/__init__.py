"""`dsrv`: the direct spring-operated relief valve on a compressible reservoir, the relief-
valve literature's reference case (Licsko, Champneys & Hos 2009), as a valve type of the
workbench (rom.valves). Its Hopf boundary is known in closed form (model.routh_hopf)."""

from rom.valves.dsrv.valve import DSRV, DsrvValve

__all__ = ["DSRV", "DsrvValve"]
