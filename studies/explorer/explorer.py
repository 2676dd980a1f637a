"""`Explorer`: the design explorer's view-model. It holds the state of one page (the model,
the current design, the map's axes, the saved designs A/B/C) and turns it into tables and
data for figures; every action either applies or raises an ExplorerError whose message the
page shows. No browser, no Panel: tests drive it directly.

    ex = Explorer("default")                       # or Explorer(wb), Explorer(None)
    ex.set_value("orifice_diameter_mm", 2.2)       # validated; outside the trained range: flagged
    ex.predictions().rows                          # margin +- std, P(stable), P(hard), noise...
    ex.set_axes("orifice_diameter_mm", "spool_mass_g"); ex.margin_map(); ex.hard_band()
    ex.set_map_source("surrogate")                 # the learned margin instead of the exact
    ex.verify()                                    # the physics over the envelope (seconds)
    ex.save("A"); ex.comparison()
    ex.load_design_file(data, "recommended.toml"); ex.design_file()
"""

from __future__ import annotations

import logging
import tempfile
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from rom import Design
from rom.errors import WorkbenchError
from studies.explorer import model as models
from studies.explorer import other
from studies.explorer.params import ExplorerError, ParamSpec, parameter_specs, with_value
from studies.explorer.predictions import Predictions, predict, spec_limits
from studies.explorer.verify import Verification, verify
from studies.explorer.views import (
    MAP_SOURCES,
    HardBand,
    MapData,
    hard_band,
    map_key,
    margin_map,
    pq_data,
)

log = logging.getLogger(__name__)

SLOTS = ("A", "B", "C")
PREFERRED_AXES = ("orifice_diameter_mm", "spring_rate_n_per_mm", "spool_mass_g", "flow_lpm")
COMPARED = ("margin", "margin_rom", "p_stable", "p_hard", "noise", "band", "p_in_rated")
MAX_FILE_BYTES = 1_000_000


@dataclass(frozen=True)
class Saved:
    """A design saved in a slot, with what the page knew of it then.

    Attributes
    ----------
    slot : str
        ``"A"``, ``"B"`` or ``"C"``.
    design : Design
        The design saved.
    predictions : Predictions
        Its predictions when saved.
    verification : Verification or None
        Its verification when saved (None: not verified then).
    """

    slot: str
    design: Design
    predictions: Predictions
    verification: Verification | None = None


class _Cache:
    """A small thread-safe LRU (the page's thread and the background workers share it)."""

    def __init__(self, size: int):
        self.size, self.data, self.lock = size, OrderedDict(), threading.Lock()

    def get(self, key, make):
        with self.lock:
            if key in self.data:
                self.data.move_to_end(key)
                return self.data[key]
        value = make()
        with self.lock:
            self.data[key] = value
            while len(self.data) > self.size:
                self.data.popitem(last=False)
        return value

    def peek(self, key):
        with self.lock:
            return self.data.get(key)

    def clear(self):
        with self.lock:
            self.data.clear()


# Shared by every page of the process (a server's tabs): keyed on the model's name and
# version and the design, so a second session on the same design computes nothing.
SHARED = {"predictions": _Cache(256), "maps": _Cache(64), "verified": _Cache(64)}


class Explorer:
    """The state of one explorer page and everything it shows (see the module docstring).

    Parameters
    ----------
    model : str, Workbench or None
        A registered model's name (its champion is loaded), a loaded model, or None (the
        exact ROM and the physics only). A name that does not load leaves no model and its
        message in `model_error`.
    design : Design, optional
        The starting design; default the valve type's nominal.
    device : str
        Where the model runs: ``"cpu"``, ``"cuda"`` or ``"auto"``.
    valve : str, optional
        The valve type (`rom.valves`); default the design's, else the poppet.

    Raises
    ------
    ExplorerError
        A loaded model of another valve type, or a design of another type than `valve`.
    ValveTypeError
        An unknown valve type.

    Examples
    --------
    >>> from studies.explorer.explorer import Explorer
    >>> ex = Explorer(None)  # doctest: +SKIP
    >>> ex.set_value("orifice_diameter_mm", 2.2).orifice_diameter_mm  # doctest: +SKIP
    2.2
    >>> list(ex.predictions().rows.index)  # doctest: +SKIP
    ['margin_rom', 'p_in_rated']
    """

    def __init__(self, model="default", design: Design | None = None, device: str = "cpu",
                 valve: str | None = None):
        from rom.valves import valve_of, valve_type

        self.device = device
        self.valve = valve or (valve_of(design) if design is not None else "poppet")
        self.vt = valve_type(self.valve)  # another type's figures: studies.explorer.other
        self.wb = None
        self.model_error = ""
        try:
            self.wb = self._checked(models.load_model(model, device)
                                    if isinstance(model, str) else model)
        except ExplorerError as exc:
            self.model_error = str(exc)
            log.warning("%s", exc)
        self.limits = spec_limits() if self.valve == "poppet" else other.limits_of(self.vt)
        if design is not None and valve_of(design) != self.valve:
            raise ExplorerError(f"the design is a {valve_of(design)}, the explorer a "
                                f"{self.valve}")
        self.design = design if design is not None else self.vt.design()
        self.saved: dict[str, Saved] = {}
        self.map_source = "rom"
        self._predictions = SHARED["predictions"]
        self._maps = SHARED["maps"]
        self._verified = SHARED["verified"]
        self._configure()

    # ---- the model -----------------------------------------------------------------------
    def _checked(self, wb):
        """The model, unless it was trained on another valve type (an ExplorerError)."""
        if wb is None:
            return None
        trained_on = getattr(getattr(wb, "surrogate", None), "features", None)
        trained_on = getattr(trained_on, "valve", "poppet") or "poppet"
        if trained_on != self.valve:
            raise ExplorerError(f"model {wb.name!r} was trained on the {trained_on}, and this "
                                f"explorer shows a {self.valve}: give a {self.valve} model "
                                f"(--model {self.valve} after `make all VALVE={self.valve}`)")
        return wb

    def _configure(self) -> None:
        configured = models.configured_ranges(self.valve)
        self.ranges = models.trained_ranges(self.wb) or configured
        self.specs: list[ParamSpec] = parameter_specs(models.trained_ranges(self.wb),
                                                      configured, self.valve)
        choices = self.axis_choices
        pick = list(dict.fromkeys([a for a in PREFERRED_AXES if a in choices] + choices))
        self.x, self.y = (pick if len(pick) >= 2 else list(PREFERRED_AXES))[:2]

    @property
    def model_key(self) -> tuple:
        """What the cached figures depend on of the model: its name and version (a model
        without a version, a test's: its identity)."""
        if self.wb is None:
            return ("", "")
        return (getattr(self.wb, "name", ""), getattr(self.wb, "version", None) or id(self.wb))

    @property
    def model_label(self) -> str:
        return models.model_label(self.wb)

    def load_model(self, name: str) -> None:
        """Switch to model `name`; on an error the current one stays and the error is raised.

        Parameters
        ----------
        name : str
            The registered model's name.

        Raises
        ------
        ExplorerError
            The model does not load, or was trained on another valve type.
        """
        wb = self._checked(models.load_model(name, self.device))
        self.wb, self.model_error = wb, ""
        self._configure()  # the caches' keys hold the model's name and version

    # ---- the design ----------------------------------------------------------------------
    def set_value(self, name: str, value) -> Design:
        """One parameter of the current design; an out-of-range value is an ExplorerError
        (the design is kept), a value beyond the trained range is applied and flagged.

        Parameters
        ----------
        name : str
            The design field.
        value : float, int or str
            Its new value (`studies.explorer.params.with_value`).

        Returns
        -------
        Design
            The new current design.

        Raises
        ------
        ExplorerError
            An unknown field or a value outside its valid range.
        """
        self.design = with_value(self.design, name, value)
        return self.design

    def set_design(self, design: Design) -> Design:
        """Make `design` the current one.

        Parameters
        ----------
        design : Design
            A design of the explorer's valve type.

        Returns
        -------
        Design
            The design.

        Raises
        ------
        ExplorerError
            Not a design of the explorer's valve type.
        """
        kind = getattr(design, "valve", "poppet" if isinstance(design, Design) else None)
        if kind != self.valve:
            raise ExplorerError(f"not a {self.valve} design: {design!r}")
        self.design = design
        return design

    def starting_points(self) -> dict[str, Design]:
        """The one-click starting points of the valve type (`model.starting_points`).

        Returns
        -------
        dict of str to Design
            The designs by label.
        """
        return models.starting_points(self.valve)

    def start_from(self, label: str) -> Design:
        """Make a starting point the current design.

        Parameters
        ----------
        label : str
            Its label (a key of `starting_points`).

        Returns
        -------
        Design
            The new current design.

        Raises
        ------
        ExplorerError
            No starting point of that label.
        """
        points = self.starting_points()
        if label not in points:
            raise ExplorerError(f"no starting point {label!r}; there are {list(points)}")
        return self.set_design(points[label])

    def outside(self, design: Design | None = None) -> dict[str, str]:
        """{parameter: sentence} where the design leaves what the model was trained on.

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.

        Returns
        -------
        dict of str to str
            Empty without a model or inside the trained space.
        """
        pred = self.predictions(design)
        return {s.split(" ", 1)[0]: s for s in pred.outside}

    # ---- what the page shows -------------------------------------------------------------
    def _current(self, design: Design | None) -> Design:
        return self.design if design is None else design

    def predictions(self, design: Design | None = None) -> Predictions:
        """The live figures of the design (cached by model and design).

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.

        Returns
        -------
        Predictions
            `studies.explorer.predictions.predict` (another type: `other.predict`).
        """
        design = self._current(design)
        if self.valve != "poppet":
            return self._predictions.get((self.model_key, design), lambda: other.predict(
                self.vt, self.wb, design, self.limits))
        return self._predictions.get((self.model_key, design),
                                     lambda: predict(self.wb, design, self.limits))

    @property
    def axis_choices(self) -> list[str]:
        """The parameters a map can span: those with a slider."""
        return [s.name for s in self.specs if s.lo < s.hi]

    def set_axes(self, x: str, y: str) -> None:
        """The map's axes.

        Parameters
        ----------
        x, y : str
            Two different parameters of `axis_choices`.

        Raises
        ------
        ExplorerError
            A parameter without a range to map, or x = y.
        """
        for what, name in (("x", x), ("y", y)):
            if name not in self.axis_choices:
                raise ExplorerError(f"map {what}: {name!r} has no range to map; choose one of "
                                    f"{self.axis_choices}")
        if x == y:
            raise ExplorerError(f"the map's x and y are both {x!r}: choose two parameters")
        self.x, self.y = x, y

    def set_map_source(self, source: str) -> None:
        """What the map shows: "rom" (the exact ROM's margin) or "surrogate" (its mean).

        Parameters
        ----------
        source : {"rom", "surrogate"}
            The map's source.

        Raises
        ------
        ExplorerError
            An unknown source, or "surrogate" without a model or for another valve type.
        """
        if source not in MAP_SOURCES:
            raise ExplorerError(f"map source {source!r}: choose one of {list(MAP_SOURCES)}")
        if source == "surrogate" and (self.wb is None or self.valve != "poppet"):
            raise ExplorerError("the surrogate's map needs a model: load one first"
                                if self.valve == "poppet" else f"a {self.valve}'s map is the "
                                "exact linearization's (rom)")
        self.map_source = source

    def margin_map(self, design: Design | None = None, x: str | None = None,
                   y: str | None = None) -> MapData:
        """The stability map of the current source (cached: moving the design along x or y
        only moves its marker).

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.
        x, y : str, optional
            The map's parameters; default the page's axes.

        Returns
        -------
        MapData
            The margin over x and y (`views.margin_map`).
        """
        design, x, y = self._current(design), x or self.x, y or self.y
        source = self.map_source
        key = (source, self.model_key, *map_key(design, x, y, self.ranges))
        if self.valve != "poppet":
            return self._maps.get(key, lambda: other.margin_map(self.vt, design, x, y,
                                                                self.ranges))
        return self._maps.get(key, lambda: margin_map(design, x, y, self.wb, self.ranges,
                                                      source))

    def hard_band(self, design: Design | None = None, x: str | None = None,
                  y: str | None = None) -> HardBand:
        """The surrogate's P(hard) over the same map (coarser; where it was trained).

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.
        x, y : str, optional
            The map's parameters; default the page's axes.

        Returns
        -------
        HardBand
            The band, or none with its note (`views.hard_band`).
        """
        design, x, y = self._current(design), x or self.x, y or self.y
        key = ("hard", self.model_key, *map_key(design, x, y, self.ranges))
        if self.valve != "poppet":
            return self._maps.get(key, lambda: other.hard_band(self.vt))
        return self._maps.get(key, lambda: hard_band(design, x, y, self.wb,
                                                     self.limits.p_hard_max, self.ranges))

    def map_cached(self, design: Design | None = None, x: str | None = None,
                   y: str | None = None) -> tuple[bool, bool]:
        """Whether the map and the P(hard) band of these axes are already computed.

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.
        x, y : str, optional
            The map's parameters; default the page's axes.

        Returns
        -------
        (bool, bool)
            The map cached, the band cached.
        """
        design, x, y = self._current(design), x or self.x, y or self.y
        key = (self.model_key, *map_key(design, x, y, self.ranges))
        return (self._maps.peek((self.map_source, *key)) is not None,
                self._maps.peek(("hard", *key)) is not None)

    def pq(self, design: Design | None = None) -> pd.DataFrame:
        """The p-Q characteristic of the design and the saved ones (exact equilibrium).

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.

        Returns
        -------
        pandas.DataFrame
            design, flow_lpm, fluid_temp_c, p_in_mpa, on_stop (`views.pq_data`).
        """
        saved = {slot: s.design for slot, s in self.saved.items()}
        if self.valve != "poppet":
            return other.pq_data(self.vt, self._current(design), saved, self.limits)
        return pq_data(self._current(design), saved, self.limits)

    def verify(self, design: Design | None = None) -> Verification:
        """The physics over the envelope (seconds; the page runs it in the background).

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.

        Returns
        -------
        Verification
            The verdict and tables (cached by model and design).
        """
        design = self._current(design)
        pred = self.predictions(design)
        key = (self.model_key, design)
        if self.valve != "poppet":
            return self._verified.get(key, lambda: other.verify(self.vt, design, pred))
        return self._verified.get(key, lambda: verify(design, pred))

    def verification(self, design: Design | None = None) -> Verification | None:
        """The verification of the design if it has run (None otherwise).

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.

        Returns
        -------
        Verification or None
            The cached verification.
        """
        return self._verified.peek((self.model_key, self._current(design)))

    # ---- saved designs -------------------------------------------------------------------
    def save(self, slot: str) -> Saved:
        """Save the current design, its predictions and verification in a slot.

        Parameters
        ----------
        slot : str
            ``"A"``, ``"B"`` or ``"C"`` (a saved one is replaced).

        Returns
        -------
        Saved
            What was saved.

        Raises
        ------
        ExplorerError
            An unknown slot.
        """
        if slot not in SLOTS:
            raise ExplorerError(f"slot {slot!r}: choose one of {list(SLOTS)}")
        saved = Saved(slot, self.design, self.predictions(), self.verification())
        self.saved[slot] = saved
        return saved

    def comparison(self) -> pd.DataFrame:
        """The saved designs side by side: a column per slot; rows: what differs from the
        nominal, the predicted figures (as the page shows them), in domain, the verdict.

        Returns
        -------
        pandas.DataFrame
            Text, a column per saved slot ("n/a" where a slot lacks a row); empty when
            nothing is saved.
        """
        if not self.saved:
            return pd.DataFrame()
        cols = {}
        for slot, s in sorted(self.saved.items()):
            changes = s.design.changes()
            col = {"design": ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                                       for k, v in changes.items()) or "nominal"}
            for key in COMPARED:
                if key in s.predictions.rows.index:
                    col[s.predictions.rows.loc[key, "quantity"]] = s.predictions.text(key)
            col["in the trained space"] = ("no model" if not s.predictions.learned else
                                           "yes" if s.predictions.in_domain else "no")
            v = s.verification or self.verification(s.design)
            col["verdict (physics)"] = v.verdict if v else "not verified"
            cols[slot] = col
        return pd.DataFrame(cols).fillna("n/a")

    # ---- design files --------------------------------------------------------------------
    def design_file(self, design: Design | None = None) -> bytes:
        """The design as TOML (exactly `Design.to_toml`).

        Parameters
        ----------
        design : Design, optional
            The design; default the current one.

        Returns
        -------
        bytes
            The file's content, its note naming the model.
        """
        with tempfile.TemporaryDirectory() as tmp:
            path = self._current(design).to_toml(Path(tmp) / "design.toml",
                                                   note=f"saved by poppet explore "
                                                   f"({self.model_label})")
            return path.read_bytes()

    def load_design_file(self, data: bytes, filename: str = "design.toml") -> Design:
        """Read an uploaded design file (what `Design.to_toml` writes) and make it current;
        an ExplorerError naming the file and what is wrong otherwise.

        Parameters
        ----------
        data : bytes
            The file's content (at most `MAX_FILE_BYTES`).
        filename : str
            Its name as uploaded (only the last part is used, in messages).

        Returns
        -------
        Design
            The new current design.

        Raises
        ------
        ExplorerError
            An empty or too large file, one that does not load as a design, or a design of
            another valve type.
        """
        name = Path(str(filename or "design.toml")).name
        if not data:
            raise ExplorerError(f"design file {name} is empty")
        if len(data) > MAX_FILE_BYTES:
            raise ExplorerError(f"design file {name} is {len(data)} bytes: a design file is "
                                "a few lines of TOML")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / name
            path.write_bytes(data)
            try:
                design = Design.from_toml(path)
            except WorkbenchError as exc:
                raise ExplorerError(str(exc).replace(str(path), name)
                                    .replace(str(Path(tmp)), "")) from None
        return self.set_design(design)


__all__ = ["SLOTS", "PREFERRED_AXES", "COMPARED", "MAX_FILE_BYTES", "Saved", "SHARED", "Explorer"]
