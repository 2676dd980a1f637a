"""The workbench's error base. Every error it raises on purpose derives from `WorkbenchError`
and keeps its built-in base (`ValueError`, `RuntimeError`, ...), so both kinds of `except` work."""

from __future__ import annotations


class WorkbenchError(Exception):
    """Base of the errors the workbench raises on purpose; file-related ones name the file."""


class InvalidNameError(WorkbenchError, ValueError):
    """A dataset, model, study, version or tag name that could escape its folder."""


class RegistryError(WorkbenchError, RuntimeError):
    """A registry file is missing, corrupted or does not match its manifest; names the file."""


class LockedError(WorkbenchError, RuntimeError):
    """Another process holds the writer lock of a dataset, model registry or study."""
