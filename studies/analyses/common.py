"""What every analysis shares: the result object, its folder, designs given in any form
(a Design, a dict of overrides, a design file), parameter-name checks, the envelope and the
[analyses] settings."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import pandas as pd
from pydantic import Field

from rom.config.section import Section
from rom.design import FIELD_BY_NAME, NUMERIC_FIELDS, Design
from rom.errors import WorkbenchError, with_suggestions
from studies.common import as_design as common_as_design
from studies.common import at_points, design_rows, envelope_from, output_folder, timestamped


class AnalysisError(WorkbenchError, ValueError):
    """Bad arguments of an analysis (the message names the argument, value and what is
    valid)."""


@dataclass
class AnalysisResult:
    """What an analysis returns: its headline figures, its main table, where its report is.

    Attributes
    ----------
    kind : str
        The analysis: ``"check"``, ``"compare"``, ``"stability_map"``, ``"sensitivity"``,
        ``"tolerance"``, ``"spectrum"``, ...
    summary : dict
        The headline figures (each analysis documents its keys).
    table : pandas.DataFrame
        The main table (a row per point, design, sample or band).
    folder : Path or None
        The report's folder (report.md, plots/, tables); None when not written.
    extra : dict
        Further tables of some analyses (e.g. a map's continuation curves).
    """

    kind: str
    summary: dict
    table: pd.DataFrame
    folder: Path | None = None
    extra: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        head = ", ".join(f"{k}={_short(v)}" for k, v in list(self.summary.items())[:6])
        where = f"; report {self.folder / 'report.md'}" if self.folder else ""
        return f"AnalysisResult({self.kind}: {head}; .table {self.table.shape}{where})"


def _short(v):
    return f"{v:.4g}" if isinstance(v, float) else repr(v)


class AnalysisSettings(Section):
    """The engineering analyses (`poppet check|compare|map|sensitivity|tolerance`): the sizes
    of their Monte Carlo runs; their limits are [spec]'s, their envelope [search]'s.

    Attributes
    ----------
    tolerance_samples : int
        Monte Carlo samples of a tolerance analysis (on the surrogate), 10 to 10000000.
    verify_samples : int
        Of those, re-run with the physics at every envelope point, 0 to 100000.

    Examples
    --------
    >>> from studies.analyses.common import AnalysisSettings
    >>> AnalysisSettings.parse({"verify_samples": 5}).verify_samples
    5
    """

    section: ClassVar[str] = "analyses"
    order: ClassVar[int] = 41
    moved: ClassVar[dict[str, str]] = {
        "noise_limit_db": "[spec] noise_limit_db (or noise_below_reference_db)",
        "m_min": "[spec] m_min (with [spec] require_stable = true)"}

    tolerance_samples: int = Field(1000, ge=10, le=10_000_000, description="Monte Carlo "
                                   "samples of a tolerance analysis (on the surrogate)",
                                   json_schema_extra={"unit": "count"})
    verify_samples: int = Field(20, ge=0, le=100_000, description="of those, re-run with "
                                "the physics at every envelope point",
                                json_schema_extra={"unit": "count"})


def settings(cfg=None) -> AnalysisSettings:
    """The [analyses] section of a config.

    Parameters
    ----------
    cfg : Config, optional
        A loaded config; default the embedded one (`rom.config.load_config`).

    Returns
    -------
    AnalysisSettings
        Its [analyses] section.

    Examples
    --------
    >>> from studies.analyses.common import settings
    >>> settings().tolerance_samples > 0
    True
    """
    from rom.config import load_config

    return (cfg or load_config()).analyses


def spec_limits(envelope, cfg=None, base=None, noise: bool = True,
                spec_overrides: dict | None = None, **evaluate_options):
    """The [spec] of the config (with `spec_overrides`; None values ignored) resolved on its
    reference; a relative noise limit comes from the reference's physics over the config's
    search envelope (the spec's own), whatever `envelope` the analysis looks at.

    Parameters
    ----------
    envelope : Envelope or dict or None
        The analysis' envelope (not used: the noise reference is the config's envelope).
    cfg : Config, optional
        A loaded config; default the embedded one.
    base : Design, dict or path, optional
        The base design relative limits are taken on, unless [spec] reference names one.
    noise : bool
        Run the reference's physics for a relative noise, pulsation and impacts limit.
    spec_overrides : dict, optional
        [spec] keys to change (None values ignored).
    **evaluate_options
        Passed to `rom.evaluate` and the reference's transient (``method``).

    Returns
    -------
    SpecLimits
        The resolved limits.

    Raises
    ------
    AnalysisError
        An invalid override, or a spec that cannot be resolved on its reference.

    Examples
    --------
    >>> from studies.analyses.common import spec_limits
    >>> limits = spec_limits(None, noise=False, spec_overrides={"transient": False})
    >>> limits.reference_label, round(limits.p_in_hi_mpa / limits.p_in_ref_mpa, 6)
    ('nominal', 1.15)
    """
    from rom.config import load_config
    from studies.spec import resolve

    cfg = cfg or load_config()
    spec = cfg.spec
    changes = {k: v for k, v in (spec_overrides or {}).items() if v is not None}
    try:
        spec = spec.replace(**changes) if changes else spec
        return resolve(spec, base, envelope_of(None, cfg), noise=noise, **evaluate_options)
    except ValueError as exc:
        if isinstance(exc, AnalysisError):
            raise
        raise AnalysisError(f"the spec cannot be resolved: {exc}") from None


def analysis_folder(kind: str, name: str | None, write: bool) -> Path | None:
    """The report folder of an analysis, created: ``$ARTIFACTS_DIR/analyses/<name>/``.

    Parameters
    ----------
    kind : str
        The analysis (the default name's prefix).
    name : str or None
        The folder name; None: ``<kind>-<local time>``.
    write : bool
        False: no folder (None).

    Returns
    -------
    pathlib.Path or None
        The folder (with ``plots/``), or None when not writing.

    Raises
    ------
    InvalidNameError
        A name that is not a safe folder name.

    Examples
    --------
    >>> from studies.analyses.common import analysis_folder
    >>> analysis_folder("check", None, write=False) is None
    True
    """
    return output_folder("analyses", name or timestamped(kind), "analysis name") if write \
        else None


def as_design(value, what: str = "design") -> Design:
    """A Design, a dict of overrides of the nominal, or the path of a design file.

    Parameters
    ----------
    value : Design, dict, str or path
        The design, overrides of the nominal, ``"nominal"`` or a design file.
    what : str
        The argument's name in the error message.

    Returns
    -------
    Design
        The design.

    Raises
    ------
    AnalysisError
        A value of none of these types.
    InvalidDesignError
        An unknown name or a value outside its range.

    Examples
    --------
    >>> from studies.analyses.common import as_design
    >>> as_design({"seat_diameter_mm": 4.5}).seat_diameter_mm
    4.5
    """
    return common_as_design(value, what, AnalysisError)


def design_label(value, design: Design) -> str:
    """A design's label in reports: a file's stem, else its first changes from the nominal.

    Parameters
    ----------
    value : Design, dict, str or path
        The design as the caller gave it.
    design : Design
        The design it gives.

    Returns
    -------
    str
        The file's stem, ``"nominal"``, or up to two ``name=value`` changes (``...`` after
        them where there are more).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.analyses.common import design_label
    >>> design_label({"seat_diameter_mm": 4.5}, Design(seat_diameter_mm=4.5))
    'seat_diameter_mm=4.5'
    >>> design_label("designs/rec.toml", Design())
    'rec'
    """
    if isinstance(value, (str, Path)):
        return Path(value).stem
    changes = design.changes()
    if not changes:
        return "nominal"
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in list(changes.items())[:2]) + (" ..." if len(changes) > 2
                                                               else "")


def wilson_interval(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson interval of k successes in n trials.

    Parameters
    ----------
    k : int
        Successes, 0 to n.
    n : int
        Trials, at least 1.

    Returns
    -------
    tuple of float
        (low, high), fractions.

    Examples
    --------
    >>> from studies.analyses.common import wilson_interval
    >>> [round(x, 3) for x in wilson_interval(8, 10)]
    [0.49, 0.943]
    """
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return float(ci.low), float(ci.high)


def labelled_designs(items, labels, kind: str) -> tuple[list[Design], list[str]]:
    """The Designs of an analysis' designs (Designs, dicts or design files) and their labels:
    the given ones, else each design's own (design_label); duplicates get their index.

    Parameters
    ----------
    items : list or tuple
        The designs (Designs, dicts or design files), at least one.
    labels : list of str or None
        Their labels; None: `design_label` of each.
    kind : str
        The analysis, for messages.

    Returns
    -------
    designs : list of Design
        The designs.
    labels : list of str
        Their labels, unique (``"<i>: <label>"`` where any repeat).

    Raises
    ------
    AnalysisError
        No designs, a design of an unknown type, or as many labels as designs not given.

    Examples
    --------
    >>> from studies.analyses.common import labelled_designs
    >>> labelled_designs([{}, {}], None, "compare")[1]
    ['0: nominal', '1: nominal']
    """
    if not isinstance(items, (list, tuple)) or not items:
        raise AnalysisError(f"{kind}: give at least one design (a Design, a dict or a design "
                            "file)")
    designs = [as_design(d, f"{kind} design {i}") for i, d in enumerate(items)]
    labels = list(labels) if labels else [design_label(v, d) for v, d in zip(items, designs)]
    if len(labels) != len(designs):
        raise AnalysisError(f"labels: {len(labels)} for {len(designs)} designs")
    if len(set(labels)) != len(labels):
        labels = [f"{i}: {lab}" for i, lab in enumerate(labels)]
    return designs, labels


def check_parameter(name, what: str, allowed=NUMERIC_FIELDS) -> str:
    """`name`, checked to be one of the `allowed` parameters.

    Parameters
    ----------
    name : str
        The parameter.
    what : str
        The argument's name in the message.
    allowed : sequence of str
        The valid names; default every numeric design parameter.

    Returns
    -------
    str
        `name`.

    Raises
    ------
    AnalysisError
        A name not allowed (the nearest valid names suggested).

    Examples
    --------
    >>> from studies.analyses.common import check_parameter
    >>> check_parameter("seat_diameter_mm", "x")
    'seat_diameter_mm'
    """
    if name not in allowed:
        raise AnalysisError(f"{what} {with_suggestions([name], allowed)} is not a numeric "
                            f"design parameter; valid: {list(allowed)}")
    return name


def envelope_of(envelope=None, cfg=None):
    """The search envelope of the config (default), or {"flow_lpm": [...], ...}.

    Parameters
    ----------
    envelope : Envelope or dict, optional
        The envelope, or lists by field with the rest from the config's; None: the
        config's search envelope.
    cfg : Config, optional
        A loaded config; default the embedded one.

    Returns
    -------
    Envelope
        The envelope.

    Raises
    ------
    AnalysisError
        An unknown key, an empty or non-numeric list, or a value outside its range.

    Examples
    --------
    >>> from studies.analyses.common import envelope_of
    >>> envelope_of({"flow_lpm": [7.0]}).flow_lpm
    (7.0,)
    """
    from rom.config import load_config

    base = (cfg or load_config()).search.envelope
    return base if envelope is None else envelope_from(envelope, base, AnalysisError)


def at_envelope(designs, env) -> pd.DataFrame:
    """Every design (a list of Designs, or a frame of full design rows) at every envelope
    point, design-major, with a `design_index` column.

    Parameters
    ----------
    designs : list of Design or pandas.DataFrame
        The designs.
    env : Envelope
        The envelope.

    Returns
    -------
    pandas.DataFrame
        ``len(designs) * env.n`` full design rows with the points' values and
        ``design_index``.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.analyses.common import at_envelope
    >>> from studies.common import Envelope
    >>> len(at_envelope([Design(), Design()], Envelope(flow_lpm=(7.0,), fluid_temp_c=(40.0,))))
    6
    """
    return at_points(design_rows(designs), env.points())


def unit(name: str) -> str:
    """The unit of a design field.

    Parameters
    ----------
    name : str
        The field.

    Returns
    -------
    str
        Its unit (``"mm"``, ...); ``""`` for a name that is not a design field.

    Examples
    --------
    >>> from studies.analyses.common import unit
    >>> unit("seat_diameter_mm"), unit("verdict")
    ('mm', '')
    """
    spec = FIELD_BY_NAME.get(name)
    return spec.unit if spec else ""


def write_report(folder: Path | None, lines: list[str]) -> None:
    """Write ``report.md`` into the report folder.

    Parameters
    ----------
    folder : pathlib.Path or None
        The report's folder; None writes nothing.
    lines : list of str
        The report's Markdown lines.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from studies.analyses.common import write_report
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_report(Path(tmp), ["# Report"])
    ...     print((Path(tmp) / "report.md").read_text())
    # Report
    <BLANKLINE>
    """
    if folder is not None:
        (folder / "report.md").write_text("\n".join(lines) + "\n")


__all__ = ["AnalysisError", "AnalysisResult", "AnalysisSettings", "settings", "spec_limits",
           "analysis_folder", "as_design", "design_label", "wilson_interval", "labelled_designs",
           "check_parameter", "envelope_of", "at_envelope", "unit", "write_report"]
