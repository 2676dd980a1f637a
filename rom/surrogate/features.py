"""Surrogate inputs: `params` (the sampled design columns), `hybrid` (those plus cheap physics
features from the batched linearized model, docs/physics.md §4) or `released` (hybrid plus two short
nonlinear runs released from the stroke limit for the designs near the boundary,
rom.surrogate.released) or `limit_cycle` (released, with the ripple-on run extended to the
self-excited designs and its spectrum read: the spectrum model's inputs), and the
trained-domain check."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from rom.batch import design_columns, prepare
from rom.design import DESIGN_COLUMNS
from rom.errors import WorkbenchError
from rom.physics.stability import linearize, ripple_level_db, ripple_response
from rom.surrogate.released import (
    RELEASED_FEATURES,
    SPECTRAL_FEATURES,
    released_features,
    released_view,
)

if TYPE_CHECKING:
    from rom.physics.params import ModelParams

INPUT_KINDS = ("params", "hybrid", "released", "limit_cycle")
OTHER_VALVE_KINDS = ("params", "hybrid")  # what another valve type's own physics offers
# Physics features of the hybrid inputs, all from one 5x5 linearization per design.
ROM_FEATURES = ("stability_margin_rom", "freq_khz_rom", "growth_rate_rom", "x_eq_mm_rom",
                "p_in_mpa_rom", "on_stop_rom", "ripple_level_rom_db", "x_ripple_log_mm_rom")


NO_EQUILIBRIUM = ("no equilibrium: the operating point does not converge for this design "
                  "(evaluate gives it status no_equilibrium)")


class FeatureError(WorkbenchError, ValueError):
    """Query inputs cannot be turned into surrogate features; the message says which column."""


def rom_features(params: ModelParams, released: bool = False,
                 spectral: bool = False) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The ROM feature columns of validated designs (and, with `released`, the released-run
    ones) and a mask of designs whose equilibrium converged.
    growth_rate_rom = asinh(sigma_max / 100 s^-1) keeps the huge real poles tame.

    Parameters
    ----------
    params : rom.batch params
        Validated design parameters (``rom.batch.prepare(...).params``).
    released : bool
        Also the ``released_*`` columns: two short nonlinear runs from the stroke limit
        (`rom.surrogate.released.released_features`).
    spectral : bool
        Also the spectrum inputs (the ripple-on run extended to the self-excited designs);
        implies the released columns.

    Returns
    -------
    feats : dict of str to numpy.ndarray
        ROM_FEATURES (stability_margin_rom [-], freq_khz_rom [kHz], growth_rate_rom,
        x_eq_mm_rom [mm], p_in_mpa_rom [MPa], on_stop_rom (0/1), ripple_level_rom_db [dB],
        x_ripple_log_mm_rom [log10 mm]), plus the released or spectral ones when asked.
    converged : numpy.ndarray of bool
        True where the equilibrium converged.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.batch import design_columns, prepare
    >>> from rom.surrogate.features import rom_features
    >>> feats, converged = rom_features(prepare(design_columns([Design(flow_lpm=7.0)])).params)
    >>> round(float(feats["x_eq_mm_rom"][0]), 3), bool(converged[0])
    (0.452, True)
    """
    lin = linearize(params)
    forced = ripple_response(params, lin)
    f_r = params.wr / (2 * np.pi)
    out = {
        "stability_margin_rom": lin.margin,
        "freq_khz_rom": lin.freq_hz / 1e3,
        "growth_rate_rom": np.arcsinh(lin.sigma_max_per_s / 100.0),
        "x_eq_mm_rom": lin.eq.x * 1e3,
        "p_in_mpa_rom": lin.eq.p1 / 1e6,
        "on_stop_rom": np.asarray(lin.eq.on_stop, dtype=float),
        "ripple_level_rom_db": ripple_level_db(forced["p3_amp_pa"], f_r),
        "x_ripple_log_mm_rom": np.log10(forced["x_amp_m"] * 1e3 + 1e-6),
    }
    if released or spectral:
        out.update(released_features(params, lin, spectral=spectral))
    return out, lin.eq.converged


@dataclass(frozen=True)
class FeatureSpec:
    """Which inputs a surrogate reads, and the design domain it was trained on.

    Attributes
    ----------
    kind : {"params", "hybrid", "released", "limit_cycle"}
        The inputs (INPUT_KINDS); another valve type than the poppet takes "params" or
        "hybrid" only.
    design_names : tuple of str
        The sampled design columns, in order (the first columns of X).
    ranges : dict of str to (float, float)
        The trained [lo, hi] of each design name, in its column's unit.
    fixed : dict
        Design values held fixed in training (a query elsewhere is an extrapolation).
    valve : str
        The valve type it reads (``rom.valves``).

    Raises
    ------
    FeatureError
        `kind` is not one of INPUT_KINDS, or not one another valve type offers.

    Examples
    --------
    >>> from rom import Design
    >>> from rom.surrogate.features import FeatureSpec
    >>> spec = FeatureSpec("hybrid", ("flow_lpm",), {"flow_lpm": (2.0, 12.0)})
    >>> x, rom, usable, in_domain = spec.transform([Design(flow_lpm=7.0), Design(flow_lpm=15.0)])
    >>> x.shape, usable.tolist(), in_domain.tolist()
    ((2, 9), [True, True], [True, False])
    """

    kind: str
    design_names: tuple[str, ...]  # the sampled design columns, in order
    ranges: dict[str, tuple[float, float]]  # trained [lo, hi] of each design name
    fixed: dict[str, Any] = field(default_factory=dict)  # design values held fixed in training
    valve: str = "poppet"  # the valve type it reads (rom.valves)

    def __post_init__(self) -> None:
        if self.kind not in INPUT_KINDS:
            raise FeatureError(f"inputs={self.kind!r} must be one of {INPUT_KINDS}")
        if self.valve != "poppet" and self.kind not in OTHER_VALVE_KINDS:
            raise FeatureError(f"inputs={self.kind!r} read the poppet's nonlinear runs; a "
                             f"{self.valve} model takes one of {OTHER_VALVE_KINDS}")

    def valve_model(self) -> Any:
        """The rom.valves type it reads.

        Returns
        -------
        object
            The valve type (``rom.valves.valve_type(self.valve)``).
        """
        from rom.valves import valve_type

        return valve_type(self.valve)

    @property
    def names(self) -> list[str]:
        return list(self.design_names) + list(self.physics_names)

    @property
    def physics_names(self) -> tuple[str, ...]:
        """The physics feature columns after the design columns (none for `params`)."""
        if self.valve != "poppet":
            return self.valve_model().hybrid_names if self.kind == "hybrid" else ()
        return {"params": (), "hybrid": ROM_FEATURES,
                "released": ROM_FEATURES + RELEASED_FEATURES,
                "limit_cycle": ROM_FEATURES + RELEASED_FEATURES + SPECTRAL_FEATURES}[self.kind]

    def to_dict(self) -> dict[str, Any]:
        """The spec as plain JSON values (features.json of a version folder).

        Returns
        -------
        dict
            kind, design_names, ranges (lists), fixed and valve.
        """
        return {"kind": self.kind, "design_names": list(self.design_names),
                "ranges": {k: list(v) for k, v in self.ranges.items()}, "fixed": self.fixed,
                "valve": self.valve}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FeatureSpec:
        """The spec from `to_dict`'s form.

        Parameters
        ----------
        d : dict
            kind, design_names and ranges; fixed and valve optional.

        Returns
        -------
        FeatureSpec
            The spec.

        Raises
        ------
        FeatureError
            An unknown kind, or one the valve type does not offer.
        """
        return cls(d["kind"], tuple(d["design_names"]),
                   {k: (float(v[0]), float(v[1])) for k, v in d["ranges"].items()},
                   dict(d.get("fixed", {})), str(d.get("valve", "poppet")))

    @classmethod
    def from_space(cls, kind: str, space_dict: dict[str, Any],
                   valve: str = "poppet") -> FeatureSpec:
        """From a dataset manifest's space: {name: {lo, hi, log} | value}.

        The ranged names are the design names; every other design value (the valve type's
        nominal, or the space's fixed value) is held fixed.

        Parameters
        ----------
        kind : str
            The inputs (INPUT_KINDS).
        space_dict : dict
            The dataset's design space: a range {lo, hi, log} or a fixed value per name.
        valve : str
            The valve type of the designs.

        Returns
        -------
        FeatureSpec
            The spec.

        Raises
        ------
        FeatureError
            An unknown kind, or one the valve type does not offer.
        """
        from rom.valves import valve_type

        ranges = {k: (float(v["lo"]), float(v["hi"])) for k, v in space_dict.items()
                  if isinstance(v, dict)}
        nominal = valve_type(valve).design().to_dict()
        fixed = {k: v for k, v in nominal.items() if k not in ranges}
        fixed.update({k: v for k, v in space_dict.items() if not isinstance(v, dict)})
        return cls(kind, tuple(ranges), ranges, fixed, valve)

    def query_columns(self, designs: Any) -> dict[str, np.ndarray]:
        """Design columns of a query, by evaluate's rule: a Design, a dict of overrides, a list
        of those, or a DataFrame whose missing design columns take the nominal value. A cell
        that is not a valid value (NaN, a string, out of range) makes its row invalid (NaN
        predictions, the reason in `invalid_reason`), never a value. Designs of another valve
        type than the model's (rom.valves) are refused: ValveTypeError says which.

        Parameters
        ----------
        designs : Design, dict, list of those, or DataFrame
            The query.

        Returns
        -------
        dict of str to numpy.ndarray
            Every design column of the valve type, one value per design (``rom.batch``'s
            DesignColumns for the poppet).

        Raises
        ------
        ValveTypeError
            Designs of another valve type.
        UnknownParameterError
            A column or key that is not a design parameter.
        """
        from rom.valves import require_valve

        require_valve(designs, self.valve, f"this model (trained on {self.valve!r} designs)")
        if self.valve != "poppet":
            return cast("dict[str, np.ndarray]", self.valve_model().columns(designs))
        return design_columns(designs)

    def physics_inputs(self, designs: Any) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """(feature dict, converged mask) of the valid designs, every kind's physics inputs at
        once (the `limit_cycle` runs): one computation that `transform(..., shared=)` of any
        kind reuses (Workbench.predict(spectrum=True) featurizes once for both models).

        Parameters
        ----------
        designs : dict or DataFrame
            Design columns (`query_columns`) or a query `design_columns` reads.

        Returns
        -------
        tuple of (dict of str to numpy.ndarray, numpy.ndarray)
            `rom_features` with spectral inputs of the valid designs, and their converged mask;
            ({}, empty mask) when no design is valid.
        """
        cols = designs if isinstance(designs, dict) else design_columns(designs)
        batch = prepare(cols)
        if not batch.valid.any():
            return {}, np.zeros(0, dtype=bool)
        return rom_features(batch.params, spectral=True)

    def transform(self, designs: Any, shared: tuple[dict[str, np.ndarray], np.ndarray] | None = None
                  ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """(X (n, k) float, rom feature dict, usable mask, in_domain mask) of designs (a
        DataFrame or design_columns). Rows that fail Design validation or have no equilibrium
        are not usable (X is NaN). shared: physics_inputs() of the same designs.

        Parameters
        ----------
        designs : dict or DataFrame
            Design columns (`query_columns`) or a query `design_columns` reads.
        shared : tuple, optional
            `physics_inputs` of the same designs, to reuse instead of computing them again.

        Returns
        -------
        tuple
            X (n, k) float in the order of `names`, the ROM feature dict (NaN where invalid),
            the usable mask and the in_domain mask (both (n,) bool).
        """
        return self.featurize(designs, shared)[:4]

    def featurize(self, designs: Any, shared: tuple[dict[str, np.ndarray], np.ndarray] | None = None
                  ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        """transform(), plus per row why it cannot be predicted or is an extrapolation ('' where
        neither): the validation message, no equilibrium, a non-finite physics feature, or the
        first parameter outside the trained domain.

        Parameters
        ----------
        designs : dict or DataFrame
            Design columns (`query_columns`) or a query `design_columns` reads.
        shared : tuple, optional
            `physics_inputs` of the same designs, to reuse.

        Returns
        -------
        tuple
            `transform`'s four items, then the reason per row (object array of str).
        """
        if self.valve != "poppet":
            return self._featurize_other(designs)
        cols = designs if isinstance(designs, dict) else design_columns(designs)
        batch = prepare(cols)
        n = len(cols[DESIGN_COLUMNS[0]])
        x = np.full((n, len(self.names)), np.nan)
        for j, k in enumerate(self.design_names):
            x[:, j] = cols[k]
        usable = batch.valid.copy()
        reason = np.where(batch.valid, "", batch.messages).astype(object)
        rom = {k: np.full(n, np.nan) for k in ROM_FEATURES + self.physics_names}
        if batch.valid.any():
            if shared is not None:
                feats, conv = shared
                if self.kind == "released":
                    feats = released_view(feats, feats["stability_margin_rom"])
            else:
                feats, conv = rom_features(batch.params, released=self.kind == "released",
                                           spectral=self.kind == "limit_cycle")
            for k in rom:
                rom[k][batch.valid] = feats[k]
            usable[batch.valid] &= conv
        reason[batch.valid & ~usable] = NO_EQUILIBRIUM
        if self.physics_names:
            for j, k in enumerate(self.physics_names):
                x[:, len(self.design_names) + j] = rom[k]
        return self._finish(x, rom, usable, reason, cols)

    def _finish(self, x: np.ndarray, rom: dict[str, np.ndarray], usable: np.ndarray,
                reason: np.ndarray, cols: dict[str, np.ndarray]
                ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        """featurize()'s end: rows with a non-finite input are not usable (they say which);
        the trained-domain check and its reason."""
        finite = np.isfinite(x)
        for i in np.flatnonzero(usable & ~finite.all(axis=1)):
            bad = [k for k, f in zip(self.names, finite[i]) if not f]
            reason[i] = f"the surrogate input(s) {bad[:3]} are not finite for this design"
        usable &= finite.all(axis=1)
        x[~usable] = np.nan
        in_domain = self.in_domain(cols)
        outside = usable & ~in_domain
        if outside.any():
            reason[outside] = self.outside_text(cols, outside)
        return x, rom, usable, in_domain, reason

    def _featurize_other(self, designs: Any) -> tuple[
            np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        """featurize() for another valve type: its columns, its validation, its hybrid
        features (always computed: the exact margin and p_in columns of a prediction)."""
        valve = self.valve_model()
        cols = designs if isinstance(designs, dict) else valve.columns(designs)
        msgs = np.asarray(valve.validation_messages(cols), dtype=object)
        valid = msgs == ""
        n = len(msgs)
        x = np.full((n, len(self.names)), np.nan)
        for j, k in enumerate(self.design_names):
            x[:, j] = cols[k]
        rom = {k: np.full(n, np.nan) for k in valve.hybrid_names}
        usable = valid.copy()
        reason = msgs.copy()
        if valid.any():
            feats, conv = valve.hybrid_features({k: np.asarray(v)[valid]
                                                 for k, v in cols.items()})
            for k in rom:
                rom[k][valid] = feats[k]
            usable[valid] &= conv
        reason[valid & ~usable] = NO_EQUILIBRIUM
        for j, k in enumerate(self.physics_names):
            x[:, len(self.design_names) + j] = rom[k]
        return self._finish(x, rom, usable, reason, cols)

    def outside_text(self, cols: dict[str, np.ndarray], rows: np.ndarray) -> np.ndarray:
        """Per row of `rows` (a mask), the first parameter outside the trained domain.

        Parameters
        ----------
        cols : dict of str to numpy.ndarray
            Design columns.
        rows : numpy.ndarray of bool
            The rows to describe.

        Returns
        -------
        numpy.ndarray of str
            One text per selected row ("extrapolation: ..."), '' where the row is in the domain.
        """
        idx = np.flatnonzero(rows)
        out = np.full(len(idx), "", dtype=object)
        for k, (lo, hi) in self.ranges.items():
            v = np.asarray(cols[k], dtype=float)[idx]
            tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
            with np.errstate(invalid="ignore"):
                bad = (out == "") & ~((v >= lo - tol) & (v <= hi + tol))
            for i in np.flatnonzero(bad):
                out[i] = (f"extrapolation: {k}={v[i]:g} is outside the trained range "
                          f"[{lo:g}, {hi:g}]")
        for k, fixed in self.fixed.items():
            if k not in cols:
                continue
            v = np.asarray(cols[k], dtype=object)[idx]
            for i in np.flatnonzero(out == ""):
                same = (v[i] == fixed if isinstance(fixed, str)
                        else abs(float(v[i]) - float(fixed)) <= 1e-9 * abs(float(fixed)))
                if not same:
                    out[i] = (f"extrapolation: {k}={v[i]!r} where the training held it at "
                              f"{fixed!r}")
        return out

    def in_domain(self, cols: dict[str, np.ndarray]) -> np.ndarray:
        """True where every trained column lies in its trained range and the fixed values match
        (one comparison over the stacked columns: a single query costs microseconds).

        Parameters
        ----------
        cols : dict of str to numpy.ndarray
            Design columns.

        Returns
        -------
        numpy.ndarray of bool
            (n,): in the trained domain (ranges with a relative tolerance of 1e-9).
        """
        names = list(self.ranges)
        lo, hi = (np.array([self.ranges[k][i] for k in names]) for i in (0, 1))
        tol = 1e-9 * np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1.0)
        v = np.column_stack([np.asarray(cols[k], dtype=float) for k in names])
        with np.errstate(invalid="ignore"):
            ok = ((v >= lo - tol) & (v <= hi + tol)).all(axis=1)
            for k, fixed in self.fixed.items():
                if k not in cols:
                    continue
                if isinstance(fixed, str):
                    ok &= cols[k].astype(str) == fixed
                else:
                    ok &= np.abs(cols[k] - float(fixed)) <= 1e-9 * abs(float(fixed))
        return cast(np.ndarray, ok)


__all__ = ["INPUT_KINDS", "OTHER_VALVE_KINDS", "ROM_FEATURES", "NO_EQUILIBRIUM", "FeatureError",
           "rom_features", "FeatureSpec"]
