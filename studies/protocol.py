"""What the applications need of a model: a small protocol, not a concrete Workbench. Any
object with these attributes serves (the Workbench does; a test can pass a stand-in)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import pandas as pd


@runtime_checkable
class Model(Protocol):
    """A trained model the studies query.

    name, version: its registry identity (for reports and study names);
    targets: the regression targets it predicts (<target>_mean / _std columns);
    trained_ranges: {parameter: (lo, hi)} of the design space it was trained on;
    fixed_values: {parameter: value} held fixed in training (outside: extrapolation);
    has_spectrum: whether predict(spectrum=True) works;
    kind: a short description ("ensemble, released inputs");
    predict(designs, warn, with_design, spectrum) -> DataFrame of predictions."""

    name: str
    version: str

    @property
    def targets(self) -> tuple[str, ...]: ...

    @property
    def trained_ranges(self) -> dict[str, tuple[float, float]]: ...

    @property
    def fixed_values(self) -> dict[str, float]: ...

    @property
    def has_spectrum(self) -> bool: ...

    @property
    def kind(self) -> str: ...

    def predict(self, designs, warn: bool = True, with_design: bool = True,
                spectrum: bool = False) -> pd.DataFrame: ...


__all__ = ["Model"]
