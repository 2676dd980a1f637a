"""The schema of a config section: a pydantic model (types, ranges, finiteness, enums, no
unknown keys), validated at load and at every override; errors name the key, the value and
what is valid. Each package declares its own section as a `Section` subclass."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar, Self, cast

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from rom.errors import ConfigError, with_suggestions

if TYPE_CHECKING:
    from rom.config.loader import Config


def key(default: Any, description: str, unit: str = "-", **bounds: Any) -> Any:
    """A section key: its default, its one-line meaning and its unit (what `poppet config`
    prints), and pydantic's bounds (ge, le, gt, ...).

    Parameters
    ----------
    default : object
        The key's default value.
    description : str
        Its one-line meaning.
    unit : str
        Its unit, printed as "[unit]" ("-", "bool" and "name" are not printed).
    **bounds
        Passed to ``pydantic.Field``: ``ge``, ``gt``, ``le``, ``lt``, ...

    Returns
    -------
    pydantic.fields.FieldInfo
        The field, for a `Section` subclass's class body.

    Examples
    --------
    >>> from rom.config import Section
    >>> from rom.config.section import key
    >>> class Demo(Section):
    ...     section = "demo"
    ...     n: int = key(10, "designs", "count", ge=1)
    >>> Demo.documented()
    [('n', 10, 'designs [count]')]
    """
    return Field(default, description=description, json_schema_extra={"unit": unit}, **bounds)


class Section(BaseModel):
    """A config section: frozen, strict (no "1" -> 1, no bool for a number), finite floats,
    unknown keys refused. Lists from TOML become tuples. `moved` maps a key that lives
    elsewhere now to its new home, for the error message.

    Subclasses set the class variables ``section`` (the table's name), ``moved`` and
    ``order`` (where the section stands in `poppet config`), and declare their keys with `key`.

    Parameters
    ----------
    **fields
        The section's keys (those its subclass declares), validated.

    Examples
    --------
    >>> from rom.config import Section
    >>> from rom.config.section import key
    >>> class Demo(Section):
    ...     section = "demo"
    ...     n: int = key(10, "designs", "count", ge=1)
    >>> Demo.parse({"n": 3}).n
    3
    >>> Demo.parse({"n": "3"})
    Traceback (most recent call last):
    ...
    rom.errors.ConfigError: [demo] n = '3': Input should be a valid integer ...
    """

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False,
                              validate_default=True)
    section: ClassVar[str] = ""
    moved: ClassVar[dict[str, str]] = {}
    order: ClassVar[int] = 50  # where the section stands in `poppet config`

    @model_validator(mode="before")
    @classmethod
    def _lists_to_tuples(cls, values: Any) -> Any:
        return _tuples(values) if isinstance(values, dict) else values

    @classmethod
    def parse(cls, raw: dict[str, Any] | None = None, **overrides: Any) -> Self:
        """The section from a raw table (and keyword overrides), or ConfigError.

        Parameters
        ----------
        raw : dict, optional
            The section's TOML table.
        **overrides
            Keys that replace the table's; a None value is ignored.

        Returns
        -------
        Section
            The validated section (an instance of the subclass).

        Raises
        ------
        ConfigError
            `raw` is not a table, a key is unknown or a value invalid (all named in one message).
        """
        if not isinstance(raw or {}, dict):
            raise ConfigError(f"[{cls.section}] must be a table of keys, got {raw!r}")
        values = dict(raw or {})
        values.update({k: v for k, v in overrides.items() if v is not None})
        try:
            return cls(**values)
        except ValidationError as exc:
            raise ConfigError(section_error(cls, exc, values)) from None
        except TypeError as exc:  # a non-string key
            raise ConfigError(f"[{cls.section}]: {exc}") from None

    def replace(self, **changes: Any) -> Self:
        """A copy with `changes`, validated like the config (ConfigError).

        Parameters
        ----------
        **changes
            The keys to change and their new values.

        Returns
        -------
        Section
            The new section; this one is unchanged.

        Raises
        ------
        ConfigError
            A key is unknown or a value invalid.
        """
        return type(self).parse({**self.model_dump(), **changes})

    def cross_check(self, cfg: Config) -> Section | None:
        """Checks against the other sections of the loaded config (ConfigError); none by
        default. A section may return a copy of itself that replaces it (a default that
        follows another section's values).

        Parameters
        ----------
        cfg : Config
            The loaded config, every section parsed.

        Returns
        -------
        Section or None
            A copy that replaces this section in `cfg`, or None to keep it.

        Raises
        ------
        ConfigError
            In a subclass: a value that conflicts with another section.
        """
        return None

    def to_dict(self) -> dict[str, Any]:
        """Plain values (tuples as lists): what JSON and TOML hold.

        Returns
        -------
        dict
            Every key of the section with its value.
        """
        return cast(dict[str, Any], _plain(self.model_dump()))

    @classmethod
    def documented(cls) -> list[tuple[str, Any, str]]:
        """(key, default, "meaning [unit]") of every key, for the generated config text.

        Returns
        -------
        list of tuple of (str, object, str)
            One tuple per key, in declaration order; the default as a plain value.
        """
        out = []
        for name, f in cls.model_fields.items():
            extra = f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}
            unit = extra.get("unit", "")
            text = (f.description or "") + (f" [{unit}]" if unit and unit not in ("-", "bool",
                                                                                 "name") else "")
            out.append((name, _plain(f.get_default(call_default_factory=True)), text))
        return out


def _plain(v: Any) -> Any:
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def _tuples(values: dict[str, Any]) -> dict[str, Any]:
    """TOML lists as tuples, inside inline tables too."""
    return {k: tuple(v) if isinstance(v, list) else _tuples(v) if isinstance(v, dict) else v
            for k, v in values.items()}


def _valid_text(cls: type[Section], key: str) -> str:
    f = cls.model_fields.get(key)
    if f is None:
        return ""
    parts = []
    for m in f.metadata:
        for attr, sym in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
            v = getattr(m, attr, None)
            if v is not None:
                parts.append(f"{sym} {v:g}" if isinstance(v, (int, float)) else f"{sym} {v}")
    ann = f.annotation
    kind = getattr(ann, "__name__", str(ann)).replace("typing.", "")
    unit = (f.json_schema_extra or {}).get("unit", "") if isinstance(f.json_schema_extra,
                                                                      dict) else ""
    rng = f" {' and '.join(parts)}" if parts else ""
    return f"{kind}{rng}{f' [{unit}]' if unit and unit != '-' else ''}"


def section_error(cls: type[Section], exc: ValidationError, values: dict[str, Any]) -> str:
    """One message for all of a section's errors: key, value, what is valid.

    Parameters
    ----------
    cls : type of Section
        The section's schema class.
    exc : pydantic.ValidationError
        What validating `values` raised.
    values : dict
        The values validated.

    Returns
    -------
    str
        The errors joined with "; ": an unknown key with its closest valid one (or where a
        moved key lives now), else the key, its value, pydantic's message and the valid
        type and range.

    Examples
    --------
    >>> import pydantic
    >>> from rom.config import Section
    >>> from rom.config.section import key, section_error
    >>> class Demo(Section):
    ...     section = "demo"
    ...     n: int = key(10, "designs", "count", ge=1)
    >>> try:
    ...     Demo(n=0)
    ... except pydantic.ValidationError as exc:
    ...     section_error(Demo, exc, {"n": 0})
    '[demo] n = 0: Input should be greater than or equal to 1 (valid: int >= 1 [count])'
    """
    msgs = []
    for err in exc.errors():
        loc = err.get("loc", ())
        key = str(loc[0]) if loc else ""
        if err.get("type") == "extra_forbidden":
            if key in cls.moved:
                msgs.append(f"[{cls.section}] {key} moved to {cls.moved[key]}")
                continue
            msgs.append(f"unknown key {with_suggestions([key], cls.model_fields)} in "
                        f"[{cls.section}]; valid keys: {sorted(cls.model_fields)}")
            continue
        where = ".".join(str(x) for x in loc) if loc else "(section)"
        value = values.get(key, err.get("input")) if key else err.get("input")
        valid = _valid_text(cls, key)
        msgs.append(f"[{cls.section}] {where} = {value!r}: {err.get('msg', 'invalid')}"
                    + (f" (valid: {valid})" if valid else ""))
    return "; ".join(msgs)


__all__ = ["key", "Section", "section_error"]
