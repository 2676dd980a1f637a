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
    predict(designs, warn, with_design, spectrum) -> DataFrame of predictions.

    Attributes
    ----------
    name : str
        The registry name.
    version : str
        The registry version.
    targets : tuple of str
        The regression targets.
    trained_ranges : dict of str to tuple of float
        ``{parameter: (lo, hi)}`` of the trained design space.
    fixed_values : dict of str to float
        ``{parameter: value}`` held fixed in training.
    has_spectrum : bool
        Whether ``predict(spectrum=True)`` works.
    kind : str
        A short description.

    Examples
    --------
    >>> from studies.protocol import Model
    >>> isinstance(object(), Model)  # a stand-in needs every attribute
    False
    """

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
                spectrum: bool = False) -> pd.DataFrame:
        """Predictions at designs.

        Parameters
        ----------
        designs : Design, list of Design or pandas.DataFrame
            The designs.
        warn : bool
            Warn about designs outside the trained space.
        with_design : bool
            Include the design columns in the result.
        spectrum : bool
            Also predict the spectrum (where `has_spectrum`).

        Returns
        -------
        pandas.DataFrame
            One row per design: the design columns where `with_design`, then
            ``<target>_mean`` and ``<target>_std`` per target (and what else the model
            gives, e.g. ``p_hard`` and ``stability_margin_rom`` of a Workbench).
        """


__all__ = ["Model"]
