"""Exports of a design to other tools: an FMI 2.0 FMU for system simulators (rom.export.fmu)."""

from rom.export.fmu import ExportError, ExportInputError, export_fmu

__all__ = ["ExportError", "ExportInputError", "export_fmu"]
