"""What the explorer needs of a trained model and of the artifacts folder: loading a model by
name (a missing one is a message, not a traceback), its trained ranges and whether it has a
spectrum model, and the one-click starting points (the nominal, the paper's designs, the
latest search's recommendation)."""

from __future__ import annotations

import logging
from pathlib import Path

from rom import Design, Workbench
from rom.artifacts import artifacts_dir
from rom.errors import WorkbenchError
from studies.explorer.params import ExplorerError

log = logging.getLogger(__name__)

PAPER_ORIFICES_MM = (1.8, 2.0, 2.2, 2.5)  # the paper's designs: the nominal with these


def load_model(name: str, device: str = "cpu") -> Workbench:
    """The champion of model `name` in $ARTIFACTS_DIR; an ExplorerError saying where it
    looked and how to make one otherwise.

    Parameters
    ----------
    name : str
        The registered model's name (surrounding spaces dropped).
    device : str
        Where the model runs: ``"cpu"``, ``"cuda"`` or ``"auto"``.

    Returns
    -------
    Workbench
        The model's champion version.

    Raises
    ------
    ExplorerError
        An empty name, or a model that does not load (none registered, a torn file).

    Examples
    --------
    >>> from studies.explorer.model import load_model
    >>> load_model("  ")
    Traceback (most recent call last):
    ...
    studies.explorer.params.ExplorerError: give a model name (the registry's default is 'default')
    >>> load_model("default").name  # doctest: +SKIP
    'default'
    """
    name = str(name).strip()
    if not name:
        raise ExplorerError("give a model name (the registry's default is 'default')")
    try:
        return Workbench.load(name=name, device=device)
    except WorkbenchError as exc:
        raise ExplorerError(f"model {name!r} cannot be loaded: {exc}") from None
    except (OSError, ValueError) as exc:  # a name that is not a folder name, a torn file
        raise ExplorerError(f"model {name!r} cannot be loaded: {exc}") from None


def trained_ranges(wb) -> dict[str, tuple[float, float]]:
    """{parameter: (lo, hi)} the model was trained over ({} without a model).

    Parameters
    ----------
    wb : Workbench or None
        The model.

    Returns
    -------
    dict of str to (float, float)
        The trained range of each parameter that varied in training.

    Examples
    --------
    >>> from studies.explorer.model import trained_ranges
    >>> trained_ranges(None)
    {}
    >>> trained_ranges(wb)["orifice_diameter_mm"]  # doctest: +SKIP
    (1.0, 3.0)
    """
    if wb is None:
        return {}
    ranges = getattr(wb, "trained_ranges", None)
    if ranges is None:
        ranges = wb.surrogate.features.ranges
    return {k: (float(lo), float(hi)) for k, (lo, hi) in dict(ranges).items()}


def has_spectrum(wb) -> bool:
    """Whether the model has a spectrum model (the predicted 1/3-octave bands).

    Parameters
    ----------
    wb : Workbench or None
        The model.

    Returns
    -------
    bool
        False without a model.

    Examples
    --------
    >>> from studies.explorer.model import has_spectrum
    >>> has_spectrum(None)
    False
    """
    if wb is None:
        return False
    flag = getattr(wb, "has_spectrum", None)
    if flag is not None:
        return bool(flag)
    return getattr(wb.surrogate, "spectrum", None) is not None


def model_label(wb) -> str:
    """The model as the page names it: its name, version, kind and inputs, e.g.
    'default 20261216T055424-dfda5b (ensemble, released inputs)'.

    Parameters
    ----------
    wb : Workbench or None
        The model.

    Returns
    -------
    str
        The label; "no model" without one.

    Examples
    --------
    >>> from studies.explorer.model import model_label
    >>> model_label(None)
    'no model'
    """
    if wb is None:
        return "no model"
    try:
        kind = f"{wb.surrogate.kind}, {wb.surrogate.features.kind} inputs"
    except AttributeError:
        kind = str(getattr(wb, "kind", ""))
    return f"{wb.name} {wb.version} ({kind})"


def configured_ranges(valve: str = "poppet") -> dict[str, tuple[float, float]]:
    """The configured design space (the slider ranges when there is no model); another
    valve type's default space.

    Parameters
    ----------
    valve : str
        The valve type (`rom.valves`).

    Returns
    -------
    dict of str to (float, float)
        {parameter: (lo, hi)} of the config's [space] (the poppet's), or the type's default
        space; {} when the config does not load (logged).

    Raises
    ------
    ValveTypeError
        An unknown valve type.

    Examples
    --------
    >>> from studies.explorer.model import configured_ranges
    >>> configured_ranges()["orifice_diameter_mm"]
    (1.0, 3.0)
    """
    if valve != "poppet":
        from rom.valves import valve_type

        space = valve_type(valve).default_space
        return {k: (float(r["lo"]), float(r["hi"])) for k, r in space.items()}
    try:
        from rom.config import load_config

        space = load_config().space.ranges
        return {k: (float(r.lo), float(r.hi)) for k, r in space.items()}
    except Exception as exc:  # the explorer still works on the physical ranges
        log.warning("no configured design space (%s): every parameter gets a box", exc)
        return {}


def latest_recommendation(valve: str = "poppet") -> tuple[Path, Design] | None:
    """The newest $ARTIFACTS_DIR/search/<study>/recommended.toml of the valve type and its
    design (None when there is no search, or its file does not load: that is logged).

    Parameters
    ----------
    valve : str
        The valve type whose recommendation is wanted.

    Returns
    -------
    (Path, Design) or None
        The newest loadable recommended.toml of the type and its design.

    Examples
    --------
    >>> from studies.explorer.model import latest_recommendation
    >>> latest_recommendation()  # doctest: +SKIP
    """
    files = sorted((artifacts_dir() / "search").glob("*/recommended.toml"),
                   key=lambda p: p.stat().st_mtime, reverse=True)
    for path in files:
        try:
            design = Design.from_toml(path)
        except WorkbenchError as exc:
            log.warning("skipping %s: %s", path, exc)
            continue
        if getattr(design, "valve", "poppet") == valve:
            return path, design
    return None


def starting_points(valve: str = "poppet") -> dict:
    """The one-click starting points, by label: the nominal, the paper's four orifice
    diameters (the poppet's) and, when a search of the type has run, its recommendation
    ('latest search: <study>').

    Parameters
    ----------
    valve : str
        The valve type (`rom.valves`).

    Returns
    -------
    dict of str to Design
        The designs by label, in the page's order.

    Raises
    ------
    ValveTypeError
        An unknown valve type.

    Examples
    --------
    >>> from studies.explorer.model import starting_points
    >>> list(starting_points())[:5]
    ['nominal', 'paper 1.8 mm', 'paper 2 mm', 'paper 2.2 mm', 'paper 2.5 mm']
    """
    from rom.valves import valve_type

    out = {"nominal": valve_type(valve).design()}
    for d in PAPER_ORIFICES_MM if valve == "poppet" else ():
        out[f"paper {d:g} mm"] = Design(orifice_diameter_mm=d)
    latest = latest_recommendation(valve)
    if latest is not None:
        out[f"latest search: {latest[0].parent.name}"] = latest[1]
    return out


__all__ = ["PAPER_ORIFICES_MM", "load_model", "trained_ranges", "has_spectrum", "model_label",
           "configured_ranges", "latest_recommendation", "starting_points"]
