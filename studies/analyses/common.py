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
from rom.design import FIELD_BY_NAME, NUMERIC_FIELDS, Design, with_suggestions
from rom.errors import WorkbenchError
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
    of their Monte Carlo runs; their limits are [spec]'s, their envelope [search]'s."""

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
    from rom.config import load_config

    return (cfg or load_config()).analyses


def spec_limits(envelope, cfg=None, base=None, noise: bool = True,
                spec_overrides: dict | None = None, **evaluate_options):
    """The [spec] of the config (with `spec_overrides`; None values ignored) resolved on its
    reference; a relative noise limit comes from the reference's physics over the config's
    search envelope (the spec's own), whatever `envelope` the analysis looks at."""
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
    return output_folder("analyses", name or timestamped(kind), "analysis name") if write \
        else None


def as_design(value, what: str = "design") -> Design:
    """A Design, a dict of overrides of the nominal, or the path of a design file."""
    return common_as_design(value, what, AnalysisError)


def design_label(value, design: Design) -> str:
    if isinstance(value, (str, Path)):
        return Path(value).stem
    changes = design.changes()
    if not changes:
        return "nominal"
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                     for k, v in list(changes.items())[:2]) + (" ..." if len(changes) > 2
                                                               else "")


def wilson_interval(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson interval of k successes in n trials."""
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return float(ci.low), float(ci.high)


def labelled_designs(items, labels, kind: str) -> tuple[list[Design], list[str]]:
    """The Designs of an analysis' designs (Designs, dicts or design files) and their labels:
    the given ones, else each design's own (design_label); duplicates get their index."""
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
    if name not in allowed:
        raise AnalysisError(f"{what} {with_suggestions([name], allowed)} is not a numeric "
                            f"design parameter; valid: {list(allowed)}")
    return name


def envelope_of(envelope=None, cfg=None):
    """The search envelope of the config (default), or {"flow_lpm": [...], ...}."""
    from rom.config import load_config

    base = (cfg or load_config()).search.envelope
    return base if envelope is None else envelope_from(envelope, base, AnalysisError)


def at_envelope(designs, env) -> pd.DataFrame:
    """Every design (a list of Designs, or a frame of full design rows) at every envelope
    point, design-major, with a `design_index` column."""
    return at_points(design_rows(designs), env.points())


def unit(name: str) -> str:
    spec = FIELD_BY_NAME.get(name)
    return spec.unit if spec else ""


def write_report(folder: Path | None, lines: list[str]) -> None:
    if folder is not None:
        (folder / "report.md").write_text("\n".join(lines) + "\n")


__all__ = ["AnalysisError", "AnalysisResult", "AnalysisSettings", "settings", "spec_limits",
           "analysis_folder", "as_design", "design_label", "wilson_interval", "labelled_designs",
           "check_parameter", "envelope_of", "at_envelope", "unit", "write_report"]
