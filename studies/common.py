"""What the applications share: the operating envelope and the forms a design is given in
(a Design, a dict of overrides, a design file)."""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rom.design import OPTION_FIELDS, Design
from rom.errors import ConfigError, WorkbenchError

OPERATING_FIELDS = ("flow_lpm", "fluid_temp_c", "ripple_freq_hz")
# Installation conditions an envelope may also span (empty: the design's own value). Neither
# moves the equilibrium (the effective bulk modulus enters the dynamics only; the ripple
# amplitude is zero at equilibrium), so the static spec reads the (flow, temperature) points.
INSTALLATION_FIELDS = ("bulk_modulus_mpa", "ripple_pct")
ENVELOPE_FIELDS = OPERATING_FIELDS + INSTALLATION_FIELDS


@dataclass(frozen=True)
class Envelope:
    """Operating points: the full grid of the listed values (other fields from the design).

    Attributes
    ----------
    flow_lpm : tuple of float
        Flow rates, L/min.
    fluid_temp_c : tuple of float
        Fluid temperatures, degC.
    ripple_freq_hz : tuple of float
        Pump ripple frequencies, Hz.
    bulk_modulus_mpa : tuple of float
        Effective bulk moduli, MPa; empty (the default): the design's own value.
    ripple_pct : tuple of float
        Supply flow ripple amplitudes, %; empty (the default): the design's own value.

    Examples
    --------
    >>> from studies.common import Envelope
    >>> env = Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,))
    >>> env.n, env.describe()
    (3, 'flow [7.0] L/min x fluid temp [40.0] degC x ripple freq [400.0, 600.0, 800.0] Hz')
    """

    flow_lpm: tuple = (2.0, 4.5, 7.0, 9.5, 12.0)
    fluid_temp_c: tuple = (0.0, 40.0, 80.0)
    ripple_freq_hz: tuple = (400.0, 600.0, 800.0)
    bulk_modulus_mpa: tuple = ()
    ripple_pct: tuple = ()

    @property
    def axes(self) -> dict[str, tuple]:
        """The fields the grid spans, with their values (empty installation fields left out)."""
        return {k: getattr(self, k) for k in ENVELOPE_FIELDS if len(getattr(self, k))}

    def points(self) -> pd.DataFrame:
        """Every operating point of the grid.

        Returns
        -------
        pandas.DataFrame
            One row per point, one column per field of `axes` (the first field varies
            slowest).
        """
        axes = self.axes
        return pd.DataFrame(list(itertools.product(*axes.values())), columns=list(axes))

    def steady_points(self) -> pd.DataFrame:
        """The (flow, temperature) pairs: nothing else of the envelope moves an equilibrium.

        Returns
        -------
        pandas.DataFrame
            Columns ``flow_lpm`` and ``fluid_temp_c``, one row per pair.
        """
        grid = itertools.product(self.flow_lpm, self.fluid_temp_c)
        return pd.DataFrame(list(grid), columns=["flow_lpm", "fluid_temp_c"])

    @property
    def n(self) -> int:
        return int(np.prod([len(v) for v in self.axes.values()]))

    def describe(self) -> str:
        """The grid in words, with units.

        Returns
        -------
        str
            Each spanned field and its values, joined by ``" x "``.
        """
        units = {"flow_lpm": "L/min", "fluid_temp_c": "degC", "ripple_freq_hz": "Hz",
                 "bulk_modulus_mpa": "MPa", "ripple_pct": "%"}
        return " x ".join(f"{k.rsplit('_', 1)[0].replace('_', ' ')} {list(v)} {units[k]}"
                          for k, v in self.axes.items())


def envelope_from(envelope, base: Envelope | None = None, error=ConfigError) -> Envelope:
    """An Envelope, or {"flow_lpm": [...], ...} (missing keys from `base`, default the
    built-in envelope); unknown keys, empty lists, non-numbers and values a Design rejects
    are `error`s naming them.

    Parameters
    ----------
    envelope : Envelope or dict
        An Envelope (returned as it is), or lists of values by field name
        (`ENVELOPE_FIELDS`); an empty list of an installation field: the design's own value.
    base : Envelope, optional
        Where the fields a dict leaves out come from; default ``Envelope()``.
    error : type
        The exception class raised for a bad envelope.

    Returns
    -------
    Envelope
        The envelope, its values as floats.

    Raises
    ------
    ConfigError
        (or `error`) A value that is not an Envelope or a dict, an unknown key, an empty or
        non-numeric list, or a value outside its Design range.

    Examples
    --------
    >>> from studies.common import envelope_from
    >>> env = envelope_from({"flow_lpm": [7.0]})
    >>> env.flow_lpm, env.fluid_temp_c
    ((7.0,), (0.0, 40.0, 80.0))
    """
    from rom.errors import with_suggestions

    if isinstance(envelope, Envelope):
        return envelope
    if not isinstance(envelope, dict):
        raise error(f"envelope must be an Envelope or a dict of {list(ENVELOPE_FIELDS)}, "
                    f"got {type(envelope).__name__}")
    bad = [k for k in envelope if k not in ENVELOPE_FIELDS]
    if bad:
        raise error(f"envelope key(s) {with_suggestions(bad, ENVELOPE_FIELDS)} unknown; "
                    f"valid keys: {list(ENVELOPE_FIELDS)}")
    out = {k: getattr(base or Envelope(), k) for k in ENVELOPE_FIELDS}
    for k, v in envelope.items():
        vals = np.atleast_1d(np.asarray(v, dtype=object))
        if k in INSTALLATION_FIELDS and vals.size == 0:
            out[k] = ()
            continue
        if vals.size == 0 or not all(isinstance(x, (int, float, np.number))
                                     and not isinstance(x, bool) and np.isfinite(x)
                                     for x in vals):
            raise error(f"envelope {k} = {v!r} must be a non-empty list of numbers")
        for x in vals:
            try:
                Design(**{k: float(x)})
            except ValueError as exc:
                raise error(f"envelope {k}: {exc}") from None
        out[k] = tuple(float(x) for x in vals)
    return Envelope(**out)


def at_points(designs: pd.DataFrame, points: pd.DataFrame) -> pd.DataFrame:
    """Every design (a frame of full design rows) at every point (a frame of some design
    columns), design-major, with a `design_index` column.

    Parameters
    ----------
    designs : pandas.DataFrame
        One full design row per design.
    points : pandas.DataFrame
        The operating points; its columns replace those of the designs.

    Returns
    -------
    pandas.DataFrame
        ``len(designs) * len(points)`` rows: the design columns, the point's values and
        ``design_index`` (the design's row in `designs`).

    Examples
    --------
    >>> import pandas as pd
    >>> from rom import Design
    >>> from studies.common import at_points, design_rows
    >>> rows = at_points(design_rows([Design(), Design(flow_lpm=7.0)]),
    ...                  pd.DataFrame({"fluid_temp_c": [0.0, 80.0]}))
    >>> rows["design_index"].tolist(), rows["fluid_temp_c"].tolist()
    ([0, 0, 1, 1], [0.0, 80.0, 0.0, 80.0])
    """
    frame = designs.reset_index(drop=True)
    rows = frame.loc[frame.index.repeat(len(points))].reset_index(drop=True)
    for c in points.columns:
        rows[c] = np.tile(points[c].to_numpy(), len(frame))
    rows["design_index"] = np.repeat(np.arange(len(frame)), len(points))
    return rows


def points_columns(designs, points: pd.DataFrame):
    """(columns, design_index): every design at every point as validated design columns
    (rom.batch.DesignColumns: the designs are validated once, the expansion keeps the proof),
    design-major, for evaluate(); and which design each row is.

    Parameters
    ----------
    designs : Design, list of Design or pandas.DataFrame
        The designs.
    points : pandas.DataFrame
        The operating points (columns are design fields).

    Returns
    -------
    columns : rom.batch.DesignColumns
        ``len(designs) * len(points)`` validated rows.
    design_index : numpy.ndarray
        The design (its position in `designs`) of each row.

    Raises
    ------
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import Envelope, points_columns
    >>> cols, index = points_columns([Design(), Design(seat_diameter_mm=5.0)],
    ...                              Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,)).points())
    >>> index.tolist()
    [0, 0, 0, 1, 1, 1]
    """
    from rom.batch import checked_columns

    cols = checked_columns(designs if not isinstance(designs, Design) else [designs])
    n = len(cols["orifice_diameter_mm"])
    return (cols.at_points({c: points[c].to_numpy() for c in points.columns}),
            np.repeat(np.arange(n), len(points)))


def design_rows(designs) -> pd.DataFrame:
    """Full design rows (every design column) of a Design, a list of them, or a frame.

    Parameters
    ----------
    designs : Design, list of Design or pandas.DataFrame
        The designs; a frame's missing columns take the nominal values.

    Returns
    -------
    pandas.DataFrame
        One row per design, every design column, a fresh 0-based index.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.common import design_rows
    >>> rows = design_rows([Design(), Design(flow_lpm=7.0)])
    >>> len(rows), float(rows["flow_lpm"].iloc[1])
    (2, 7.0)
    """
    from rom.batch import design_frame

    if isinstance(designs, Design):
        designs = [designs]
    if isinstance(designs, list):
        return pd.DataFrame([d.to_dict() for d in designs])
    return design_frame(designs).reset_index(drop=True)


def as_design(value, what: str = "design", error=WorkbenchError) -> Design:
    """A Design, a dict of overrides of the nominal, or the path of a design file (a file or
    a dict that names another valve type gives that type's design: rom.valves).

    Parameters
    ----------
    value : Design, dict, str or path
        A design (returned as it is), overrides of the nominal, ``"nominal"`` or a design
        file (.toml).
    what : str
        The argument's name in the error message.
    error : type
        The exception class raised for a value of another type.

    Returns
    -------
    Design
        The design (or another valve type's design).

    Raises
    ------
    WorkbenchError
        (or `error`) A value of none of these types.
    InvalidDesignError
        A dict or file with an unknown name or a value outside its range.

    Examples
    --------
    >>> from studies.common import as_design
    >>> as_design({"seat_diameter_mm": 5.0}).seat_diameter_mm
    5.0
    >>> as_design("nominal") == as_design({})
    True
    """
    if isinstance(value, Design) or hasattr(value, "valve"):
        return value
    if isinstance(value, dict):
        return Design.from_dict(value)
    if isinstance(value, (str, Path)):
        if str(value) == "nominal":
            return Design()
        return Design.from_toml(value)
    raise error(f"{what}: expected a Design, a dict of parameters or a design file path, "
                f"got {type(value).__name__}")


_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


def output_folder(area: str, name: str, what: str) -> Path:
    """$ARTIFACTS_DIR/<area>/<name>/ with its plots/ folder, created; name checked as `what`
    (the analyses, the rig and calibration write their reports there).

    Parameters
    ----------
    area : str
        The folder under ``$ARTIFACTS_DIR`` (``"analyses"``, ...).
    name : str
        The run's folder name, checked by `rom.artifacts.safe_name`.
    what : str
        What the name is, for the error message.

    Returns
    -------
    pathlib.Path
        The folder, with ``plots/`` in it, both created.

    Raises
    ------
    InvalidNameError
        A name that is not a safe folder name (`rom.artifacts.safe_name`).

    Examples
    --------
    >>> import os, tempfile
    >>> from unittest import mock
    >>> from studies.common import output_folder
    >>> with tempfile.TemporaryDirectory() as tmp, mock.patch.dict(os.environ,
    ...                                                            {"ARTIFACTS_DIR": tmp}):
    ...     folder = output_folder("analyses", "demo", "name")
    ...     ok = (folder / "plots").is_dir()
    >>> folder.name, ok
    ('demo', True)
    """
    from rom.artifacts import artifacts_dir, safe_name

    folder = artifacts_dir() / area / safe_name(name, what)
    (folder / "plots").mkdir(parents=True, exist_ok=True)
    return folder


def timestamped(kind: str) -> str:
    """The default name of a run: <kind>-<local time>.

    Parameters
    ----------
    kind : str
        The run's kind (``"check"``, ...).

    Returns
    -------
    str
        ``<kind>-YYYYmmddTHHMMSS``.

    Examples
    --------
    >>> from studies.common import timestamped
    >>> name = timestamped("check")
    >>> name.startswith("check-"), len(name)
    (True, 21)
    """
    import time

    return f"{kind}-{time.strftime('%Y%m%dT%H%M%S')}"


DESIGN_HELP = ("a design file (.toml, as `Design.to_toml` and the search write), 'nominal', "
               "or overrides such as orifice_diameter_mm=2.5,flow_lpm=9")


def _is_file(text: str) -> bool:
    """A path that exists; False for text no file system takes as a name (too long)."""
    try:
        return Path(text).exists()
    except (OSError, ValueError):
        return False


def parse_design_arg(text: str):
    """A design on the command line: 'nominal' (the nominal Design), a design file (its
    path, read where it is used, so that reports are labelled by its name), overrides
    `key=value,key=value` (plain decimal numbers only: `1_5` or `0x1` are refused, not
    read as 15 or 1), or a file or 'nominal' followed by overrides of its fields
    (`rec.toml,inlet_volume_cm3=8`: a Design).

    Parameters
    ----------
    text : str
        The argument as typed.

    Returns
    -------
    Design, str or dict
        A Design ('nominal', or a base with overrides), the file's path as given, or the
        overrides as a dict (numbers as float; option fields and ``valve`` as text).

    Raises
    ------
    InvalidDesignError
        Malformed pairs, a name given twice, a value that is not a plain decimal, or an
        unknown name or out-of-range value.

    Examples
    --------
    >>> from studies.common import parse_design_arg
    >>> parse_design_arg("seat_diameter_mm=5,flow_lpm=7")
    {'seat_diameter_mm': 5.0, 'flow_lpm': 7.0}
    >>> parse_design_arg("nominal,flow_lpm=7").flow_lpm
    7.0
    """
    from rom.design import InvalidDesignError

    text = str(text).strip()
    if text == "nominal":
        return Design()
    if text.endswith(".toml") or _is_file(text):
        return text
    head, _, rest = text.partition(",")
    if rest and (head.strip() == "nominal" or head.strip().endswith(".toml")):
        base = Design() if head.strip() == "nominal" else Design.from_toml(head.strip())
        if rest.strip().endswith(".toml") or rest.strip() == "nominal":
            raise InvalidDesignError(f"design {text!r}: after {head.strip()!r} only key=value "
                                     "overrides may follow")
        return base.replace(**_pairs(rest, text))  # the base's own type checks the names
    values = _pairs(text)
    Design.from_dict(values)  # unknown names and invalid values are refused here
    return values


def _pairs(pairs: str, text: str | None = None) -> dict:
    """`key=value,key=value` as a dict (numbers float; the options and `valve` text); the
    messages name `text`, the whole argument."""
    from rom.design import InvalidDesignError

    text = pairs if text is None else text
    values = {}
    for part in pairs.split(","):
        key, sep, val = part.partition("=")
        key, val = key.strip(), val.strip()
        if not sep or not key:
            raise InvalidDesignError(f"design {text!r}: expected a .toml file, 'nominal' or "
                                     "key=value pairs separated by ','")
        if key in values:
            raise InvalidDesignError(f"design {text!r}: {key} is given twice")
        if key in OPTION_FIELDS or key == "valve":  # valve: the type (rom.valves)
            values[key] = val
        elif _NUMBER.match(val):
            values[key] = float(val)
        else:
            raise InvalidDesignError(f"design {text!r}: {key}={val!r} is not a number (a "
                                     "plain decimal such as 1.5 or 2e-3)")
    return values


__all__ = ["OPERATING_FIELDS", "INSTALLATION_FIELDS", "ENVELOPE_FIELDS", "Envelope",
           "envelope_from", "at_points", "points_columns", "design_rows", "as_design",
           "output_folder", "timestamped", "DESIGN_HELP", "parse_design_arg"]
