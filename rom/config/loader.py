"""The configuration: sections declared by the packages that own them, found as entry points
(group `poppet_workbench.config_sections` in pyproject.toml: no list of sections here), read
from a TOML file over their defaults, overridden with `--set section.key=value`, each validated
by its own schema at load and at every override. `poppet config` prints the documented
defaults of every key, generated from the schemas."""

from __future__ import annotations

import functools
import re
import tomllib
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from rom.config.section import Section
from rom.config.toml_text import toml_value
from rom.errors import ConfigError, with_suggestions

SECTION_GROUP = "poppet_workbench.config_sections"


@functools.cache
def sections() -> dict[str, Any]:
    """Every declared section: name -> its schema class (a Section, or a class with the same
    parse/to_dict/documented face), in `poppet config` order."""
    found = {}
    for ep in entry_points(group=SECTION_GROUP):
        cls = ep.load()
        if getattr(cls, "section", None) != ep.name:
            raise ConfigError(f"config section entry point {ep.name!r} loads {cls!r}, whose "
                              f"section is {getattr(cls, 'section', None)!r}")
        found[ep.name] = cls
    if not found:
        raise ConfigError(f"no config sections are registered (entry points {SECTION_GROUP}): "
                          "is the package installed? (pip install -e .)")
    return dict(sorted(found.items(), key=lambda kv: (kv[1].order, kv[0])))


@dataclass(frozen=True)
class Config:
    """Every section of a loaded config, validated: `cfg.dataset`, `cfg.search`, ... (or
    `cfg.section(name)`); `raw` is what the file and the overrides said.

    Made by `load_config`; frozen, though a section's `cross_check` may replace its entry.

    Attributes
    ----------
    values : dict of str to Section
        Each section's validated schema object, by section name.
    raw : dict
        The tables the file and the ``--set`` overrides gave, before defaults.
    source : str
        The config file's path, or "<embedded defaults>" when none was read.

    Examples
    --------
    >>> from rom.config import load_config
    >>> cfg = load_config(overrides=["dataset.n=200"])
    >>> cfg.dataset.n, cfg.section("dataset").n, cfg.raw
    (200, 200, {'dataset': {'n': 200}})
    """

    values: dict[str, Any]
    raw: dict[str, Any]
    source: str = "<embedded defaults>"

    def __getattr__(self, name: str) -> Any:
        values = self.__dict__.get("values", {})
        if name in values:
            return values[name]
        raise AttributeError(f"the config has no section {name!r}; sections: {list(values)}")

    def section(self, name: str) -> Any:
        """The validated section called `name` (as ``cfg.<name>``).

        Parameters
        ----------
        name : str
            The section's name ("dataset", "search", ...).

        Returns
        -------
        Section
            Its schema object.

        Raises
        ------
        ConfigError
            No section of that name (the message lists them).
        """
        if name not in self.values:
            raise ConfigError(f"the config has no section {with_suggestions([name], self.values)}"
                              f"; sections: {list(self.values)}")
        return self.values[name]

    def to_dict(self) -> dict[str, Any]:
        """Every section as plain values (tuples as lists), by section name.

        Returns
        -------
        dict of str to dict
            What JSON and TOML hold (`Section.to_dict` of each).
        """
        return {k: v.to_dict() for k, v in self.values.items()}


def default_config_text() -> str:
    """The documented defaults of every key of every section, as TOML (generated from the
    schemas: what `poppet config` prints, a file to copy and edit).

    Returns
    -------
    str
        The TOML text: a commented header, then each section's table with every key, its
        default and its meaning [unit] as a comment.

    Raises
    ------
    ConfigError
        No config sections are registered (the package is not installed), or an entry point
        loads a class of another section.

    Examples
    --------
    >>> import tomllib
    >>> from rom.config import default_config_text
    >>> tomllib.loads(default_config_text())["dataset"]["valve"]
    'poppet'
    """
    lines = ["# The poppet workbench's configuration: every key with its default, unit and",
             "# meaning (generated from the section schemas). Save it, edit it, pass it with",
             "# --config my.toml; override single keys with --set section.key=value",
             "# (make ... SET=\"dataset.n=200 search.n_trials=50\"). Unknown keys are errors."]
    for name, cls in sections().items():
        lines += ["", *[f"# {t}" for t in _doc_lines(cls)], f"[{name}]"]
        for key, default, text in cls.documented():
            value = toml_value(default)
            line = f"{key} = {value}"
            lines.append(f"{line:<40} # {text}" if text else line)
    return "\n".join(lines) + "\n"


def _doc_lines(cls: type) -> list[str]:
    doc = (cls.__doc__ or "").strip().split("\n\n")[0]
    return [" ".join(doc.split())] if doc else []


# Marks a [space] entry that --set reached by a key path (`space.x.lo=1.2`): the default
# range gives its other end. A table written whole (`space.x={ lo = 1 }`) must be whole.
KEY_PATH = "__key_path__"


def _apply_set(raw: dict[str, Any], assignment: str) -> None:
    """Apply one `section.key=value` override (value parsed as TOML, else a string)."""
    if "=" not in assignment or "." not in assignment.split("=", 1)[0]:
        raise ConfigError(f"--set {assignment!r}: expected section.key=value")
    path, text = assignment.split("=", 1)
    if "\n" in text or "\r" in text:
        raise ConfigError(f"--set {assignment!r}: a value must be on one line")
    from rom.config.toml_text import MAX_TOML_DEPTH, nesting_depth

    if nesting_depth(text) > MAX_TOML_DEPTH:
        raise ConfigError(f"--set {path.strip()}=...: the value nests deeper than "
                          f"{MAX_TOML_DEPTH}")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    *heads, key = path.strip().split(".")
    node = raw
    for s in heads:
        node = node.setdefault(s, {})
        if not isinstance(node, dict):
            raise ConfigError(f"--set {assignment!r}: {s} is not a section")
    node[key] = value
    if len(heads) == 2 and heads[0] == "space":  # `space.x.lo=1.2`: one end of x's range
        node[KEY_PATH] = True


# A new assignment starts where whitespace (or ';') is followed by `section.key=`.
_ASSIGNMENT_START = re.compile(r"(?:[\s;]*;[\s;]*|\s+)(?=[A-Za-z_][\w-]*(?:\.[\w-]+)+\s*=)")


def split_assignments(text: str) -> list[str]:
    """Split `SET="a.b=1 c.d={ lo = 1, hi = 2 }"` into its `section.key=value` assignments.

    A value may contain spaces (an inline table, a list); a new assignment starts only at a
    dotted key followed by '='. ';' also separates.

    Parameters
    ----------
    text : str
        The assignments as one string (what ``make ... SET="..."`` passes).

    Returns
    -------
    list of str
        The ``section.key=value`` assignments, stripped, in order.

    Examples
    --------
    >>> from rom.config import split_assignments
    >>> split_assignments("dataset.n=200 space.x={ lo = 1, hi = 2 }; search.n_trials=50")
    ['dataset.n=200', 'space.x={ lo = 1, hi = 2 }', 'search.n_trials=50']
    """
    parts = _ASSIGNMENT_START.split(text.strip(" \t\n;"))
    return [p.strip(" \t\n;") for p in parts if p.strip(" \t\n;")]


def _read(path: str | Path | None) -> tuple[dict[str, Any], str]:
    if not path:
        return {}, "<embedded defaults>"
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"config file {path.resolve()} does not exist")
    if not path.is_file():
        raise ConfigError(f"config file {path.resolve()} is not a file")
    from rom.config.toml_text import MAX_TOML_BYTES, bounded_toml

    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"config file {path} cannot be read ({exc.strerror})") from None
    return bounded_toml(data, f"config file {path}", ConfigError), str(path)


def _under(defaults: dict[str, Any], raw: dict[str, Any]) -> dict[str, Any]:
    """raw with `defaults` filled in beneath it, section by section (raw's keys win)."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in raw.items()}
    for name, values in defaults.items():
        if isinstance(out.get(name, {}), dict):
            out[name] = {**values, **out.get(name, {})}
    return out


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> Config:
    """Read the TOML config (default: every section's defaults), apply --set overrides,
    validate every section by its schema, then the checks across sections.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        The TOML file; None (or "") uses every section's defaults.
    overrides : list of str, optional
        ``section.key=value`` assignments applied over the file (a value parsed as TOML, else
        taken as a string), in order.

    Returns
    -------
    Config
        Every registered section, validated.

    Raises
    ------
    ConfigError
        The file is missing, unreadable, too large or not TOML; an override is malformed; a
        section is unknown or not a table; a key is unknown or its value invalid; a check
        across sections fails.

    Examples
    --------
    >>> from rom.config import load_config
    >>> cfg = load_config(overrides=["dataset.n=200"])
    >>> cfg.dataset.n, cfg.source
    (200, '<embedded defaults>')
    >>> load_config(overrides=["dataset.nn=200"])
    Traceback (most recent call last):
    ...
    rom.errors.ConfigError: unknown key 'nn' (did you mean 'n'?) in [dataset]; ...
    """
    raw, source = _read(path)
    for assignment in overrides or []:
        _apply_set(raw, assignment)
    known = sections()
    unknown = [k for k in raw if k not in known]
    if unknown:
        raise ConfigError(f"unknown section(s) {with_suggestions(unknown, known)} in "
                          f"{source}; valid: {list(known)}")
    bad = [k for k, v in raw.items() if not isinstance(v, dict)]
    if bad:
        raise ConfigError(f"{bad} must be sections ([name] tables), not values")
    table = raw
    for cls in known.values():  # a section may lay defaults under others (the valve type's)
        under = getattr(cls, "defaults_for", None)
        if under is not None:
            table = _under(under(raw), table)
    cfg = Config({name: (cls.parse(table.get(name, {}), table)
                         if getattr(cls, "reads_config", False) else
                         cls.parse(table.get(name, {}))) for name, cls in known.items()},
                 raw, source)
    for name, sec in list(cfg.values.items()):
        replaced = sec.cross_check(cfg)
        if replaced is not None:
            cfg.values[name] = replaced
    return cfg


__all__ = ["Config", "ConfigError", "Section", "default_config_text", "load_config",
           "sections", "split_assignments"]
