"""What a dataset part must hold to be read: the known columns with their dtypes,
design values that are valid `Design`s inside the dataset's recorded [space], and finite outputs
in every ok row (except the columns that are NaN by definition for some designs). The store
(data_gen.store) calls these on every part it reads and on every extra part before it is
written, so a tampered or foreign part is refused naming the part and the problem."""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pandas as pd

from data_gen.valve_schema import DatasetSchema, schema_of

SPLITS = ("train", "holdout")
PLANNED_PART = re.compile(r"(train|holdout)-(\d{5})\.parquet")
EXTRA_PART = re.compile(r"(train|holdout)-x-([A-Za-z0-9][A-Za-z0-9._-]*)\.parquet")

_POPPET = schema_of("poppet")
REQUIRED_COLUMNS = _POPPET.required  # the poppet's; schema_of(valve).required of another
KNOWN_COLUMNS = _POPPET.known
TEXT_COLUMNS = _POPPET.text
BOOL_COLUMNS = _POPPET.bools
NULLABLE = _POPPET.nullable


def part_kind(file: str) -> tuple[str, str, int | str] | None:
    """("planned", split, chunk) or ("extra", split, tag) from a part's file name; None when the
    name is neither.

    Parameters
    ----------
    file : str
        A part's file name (no folder).

    Returns
    -------
    tuple or None
        ``("planned", split, chunk)`` with an int chunk, ``("extra", split, tag)``, or None.

    Examples
    --------
    >>> from data_gen.verify import part_kind
    >>> part_kind("train-00003.parquet"), part_kind("train-x-round1.parquet")
    (('planned', 'train', 3), ('extra', 'train', 'round1'))
    >>> part_kind("notes.parquet") is None
    True
    """
    m = PLANNED_PART.fullmatch(file)
    if m:
        return "planned", m.group(1), int(m.group(2))
    m = EXTRA_PART.fullmatch(file)
    if m and ".." not in m.group(2):
        return "extra", m.group(1), m.group(2)
    return None


def sample_ids(prefix: str, seed: int, start: int, stop: int) -> list[str]:
    """The sample ids "<prefix>-<seed>-<i:06d>" of samples start..stop-1 (data_gen.sampling
    names its designs so, and a loaded chunk must carry its planned ones).

    Parameters
    ----------
    prefix : str
        The split ("train", "holdout") or another prefix.
    seed : int
        The sampling seed.
    start, stop : int
        The first sample's index, and one past the last.

    Returns
    -------
    list of str
        One id per sample.

    Examples
    --------
    >>> from data_gen.verify import sample_ids
    >>> sample_ids("train", 0, 3, 5)
    ['train-0-000003', 'train-0-000004']
    """
    return [f"{prefix}-{seed}-{i:06d}" for i in range(start, stop)]


def chunk_ids(split: str, seed: int, chunk: int, chunk_size: int, planned: int) -> list[str]:
    """The sample ids of a planned chunk.

    Parameters
    ----------
    split : str
        The split ("train" or "holdout"), the ids' prefix.
    seed : int
        The split's sampling seed.
    chunk : int
        The chunk's number (0 first).
    chunk_size : int
        Designs per chunk.
    planned : int
        Designs planned in the split (the last chunk may be shorter).

    Returns
    -------
    list of str
        The chunk's sample ids.

    Examples
    --------
    >>> from data_gen.verify import chunk_ids
    >>> ids = chunk_ids("train", 0, 2, 500, 1200)
    >>> len(ids), ids[0]
    (200, 'train-0-001000')
    """
    start = chunk * chunk_size
    return sample_ids(split, seed, start, min(start + chunk_size, planned))


class Space:
    """The recorded design space of a manifest: [lo, hi] per sampled parameter, a value per
    fixed one (the nominal for parameters the space does not list), of the valve type whose
    `schema` it is (data_gen.valve_schema; default: the poppet's).

    Parameters
    ----------
    space : dict
        The recorded [space] table: ``{lo, hi[, log]}`` or a value per parameter.
    schema : DatasetSchema
        The valve type's schema (``data_gen.valve_schema.schema_of``).

    Raises
    ------
    ValueError
        Not a table, a name that is not a design column, a malformed range or value
        (``DatasetStore.space`` reports it as a DatasetError).

    Examples
    --------
    >>> from data_gen.verify import Space
    >>> space = Space({"flow_lpm": {"lo": 3.0, "hi": 9.0}})
    >>> space.outside("flow_lpm", [2.0, 5.0]).tolist()
    [True, False]
    >>> space.text("flow_lpm")
    "the dataset's [space] range [3, 9]"
    """

    def __init__(self, space: Any, schema: DatasetSchema = _POPPET):
        if not isinstance(space, dict):
            raise ValueError(f"the recorded [space] is a {type(space).__name__}, not a table")
        self.schema = schema
        self.ranges: dict[str, tuple[float, float]] = {}
        self.fixed: dict[str, Any] = dict(schema.nominal)
        for name, spec in space.items():
            if name not in schema.design_columns:
                raise ValueError(f"the recorded [space] names {name!r}, not a design parameter")
            if isinstance(spec, dict):
                lo, hi = spec.get("lo"), spec.get("hi")
                if not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           and math.isfinite(v) for v in (lo, hi)) or lo > hi:
                    raise ValueError(f"the recorded [space] range of {name} is {spec!r}")
                if schema.field_by_name[name].integer:  # sampling rounds: round() is monotone
                    lo, hi = float(np.round(lo)), float(np.round(hi))
                self.ranges[name] = (float(lo), float(hi))
                self.fixed.pop(name)
            elif isinstance(spec, str) or (isinstance(spec, (int, float))
                                           and not isinstance(spec, bool)):
                self.fixed[name] = spec
            else:
                raise ValueError(f"the recorded [space] value of {name} is {spec!r}")

    def outside(self, name: str, values: np.ndarray) -> np.ndarray:
        """Mask of values of parameter `name` outside the space (NaN is outside).

        Parameters
        ----------
        name : str
            A design column.
        values : array-like
            Its values (in its unit; text for a text field).

        Returns
        -------
        numpy.ndarray of bool
            True where a value is outside its range, or differs from its fixed value.
        """
        if name in self.ranges:
            lo, hi = self.ranges[name]
            tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
            v = np.asarray(values, dtype=float)
            with np.errstate(invalid="ignore"):
                return ~((v >= lo - tol) & (v <= hi + tol))
        fixed = self.fixed[name]
        if name in self.schema.options or isinstance(fixed, str):
            return np.array([v != fixed for v in values], dtype=bool)
        v = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            return ~(np.abs(v - float(fixed)) <= 1e-9 * max(abs(float(fixed)), 1.0))

    def text(self, name: str) -> str:
        """What the space allows of parameter `name`, for messages.

        Parameters
        ----------
        name : str
            A design column.

        Returns
        -------
        str
            "the dataset's [space] range [lo, hi]" or "the dataset's fixed value v".
        """
        if name in self.ranges:
            lo, hi = self.ranges[name]
            return f"the dataset's [space] range [{lo:g}, {hi:g}]"
        return f"the dataset's fixed value {self.fixed[name]!r}"


def _py(x):
    """A numpy scalar as the Python value (its repr in messages: 55.0, not np.float64(55.0))."""
    return x.item() if isinstance(x, np.generic) else x


def _is_text(s: pd.Series) -> bool:
    return pd.api.types.is_string_dtype(s) or s.dtype == object


def column_problem(df: pd.DataFrame, schema: DatasetSchema = _POPPET) -> str:
    """'' when the frame has the dataset's columns with their dtypes (those of `schema`, the
    valve type's); else the first problem.

    Parameters
    ----------
    df : pandas.DataFrame
        A part's rows.
    schema : DatasetSchema
        The valve type's schema (default: the poppet's).

    Returns
    -------
    str
        '' or the first problem: duplicated, unknown or missing columns, a wrong dtype.

    Examples
    --------
    >>> import pandas as pd
    >>> from data_gen.verify import column_problem
    >>> column_problem(pd.DataFrame({"flow_lpn": [7.0]}))
    "unknown column(s) ['flow_lpn'] (not in the poppet dataset schema, data_gen.valve_schema)"
    """
    dup = df.columns[df.columns.duplicated()].unique().tolist()
    if dup:
        return f"duplicated column(s) {dup}"
    unknown = [c for c in df.columns if c not in schema.known]
    if unknown:
        return (f"unknown column(s) {unknown[:5]} (not in the {schema.valve} dataset schema, "
                "data_gen.valve_schema)")
    missing = [c for c in schema.required if c not in df.columns]
    if missing:
        return f"lacks the column(s) {missing[:5]}"
    for c in df.columns:
        s = df[c]
        if c in schema.text:
            if not _is_text(s):
                return f"column {c!r} has dtype {s.dtype} (expected text)"
            must = s if c in ("sample_id", "status", *schema.options) else s[s.notna()]
            bad = [v for v in must.to_numpy(dtype=object) if not isinstance(v, str)]
            if bad:
                return f"column {c!r} holds {bad[0]!r} (expected text)"
        elif c in schema.bools:
            if not (pd.api.types.is_bool_dtype(s) or s.dtype == object):
                return f"column {c!r} has dtype {s.dtype} (expected bool)"
        elif not (pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s)):
            kinds = sorted({type(v).__name__ for v in s.to_numpy(dtype=object)[:50]})
            return f"column {c!r} has dtype {s.dtype} holding {kinds} (expected numbers)"
    return ""


def row_problems(df: pd.DataFrame, space: Space) -> np.ndarray:
    """Per row, '' or why it does not belong in the dataset: a design value outside the
    recorded space, a design that is not a valid Design (rows recorded as invalid_design
    excepted), a non-finite output in an ok row, a non-bool flag in an ok row. The frame must
    pass column_problem first.

    Parameters
    ----------
    df : pandas.DataFrame
        A part's rows, with the dataset's columns.
    space : Space
        The dataset's recorded design space.

    Returns
    -------
    numpy.ndarray of str
        Per row '' or its first problem.

    Examples
    --------
    Linear-analysis rows (their simulation outputs NaN) do not belong in a dataset:

    >>> import rom
    >>> from data_gen.verify import Space, row_problems, sample_ids
    >>> rows = rom.evaluate([rom.Design(flow_lpm=3.0), rom.Design(flow_lpm=9.0)],
    ...                     simulate=False)
    >>> rows.insert(0, "sample_id", sample_ids("train", 0, 0, 2))
    >>> for why in row_problems(rows, Space({"flow_lpm": {"lo": 2.0, "hi": 8.0}})):
    ...     print(why)
    x_pp_mm=nan in an ok row is not finite
    flow_lpm=9.0 is outside the dataset's [space] range [2, 8]
    """
    n = len(df)
    msgs = np.full(n, "", dtype=object)

    def flag(bad: np.ndarray, text_of) -> None:
        for i in np.flatnonzero(np.asarray(bad, dtype=bool) & (msgs == "")):
            msgs[i] = text_of(i)

    schema = space.schema
    cols = {k: df[k].to_numpy(dtype=float) for k in schema.numeric}
    cols.update({k: df[k].to_numpy(dtype=object) for k in schema.options})
    for k in schema.design_columns:
        flag(space.outside(k, cols[k]), lambda i, k=k: (
            f"{k}={_py(cols[k][i])!r} is outside {space.text(k)}"))
    status = df["status"].to_numpy(dtype=object)
    why = np.asarray(schema.validate(cols), dtype=object)
    flag((why != "") & (status != "invalid_design"), lambda i: f"not a valid design: {why[i]}")
    ok = status == "ok"
    for c in df.columns:
        if c in schema.nullable or c in schema.text or c in schema.design_columns:
            continue
        if c in schema.bools:
            v = df[c].to_numpy(dtype=object)
            bad = ok & np.array([not isinstance(x, (bool, np.bool_)) for x in v], dtype=bool)
            flag(bad, lambda i, c=c, v=v: f"{c}={_py(v[i])!r} in an ok row (expected "
                                          "True/False)")
            continue
        v = df[c].to_numpy(dtype=float)
        flag(ok & ~np.isfinite(v), lambda i, c=c, v=v: f"{c}={_py(v[i])!r} in an ok row is "
                                                        "not finite")
    return msgs


def part_problem(df: pd.DataFrame, space: Space, ids: list[str] | None = None) -> str:
    """'' or the first problem of a whole part: its columns, then (with `ids`, a planned
    chunk's sample ids) its sample ids, then its rows.

    Parameters
    ----------
    df : pandas.DataFrame
        A part's rows.
    space : Space
        The dataset's recorded design space (and its schema).
    ids : list of str, optional
        A planned chunk's sample ids, in order; None skips that check (an extra part).

    Returns
    -------
    str
        '' or the first problem (for rows: the first bad row, and how many are bad).

    Examples
    --------
    >>> import rom
    >>> from data_gen.verify import Space, part_problem, sample_ids
    >>> rows = rom.evaluate([rom.Design(flow_lpm=3.0)], simulate=False)
    >>> rows.insert(0, "sample_id", sample_ids("train", 0, 0, 1))
    >>> part_problem(rows, Space({}), ids=["train-0-000001"])
    "its sample ids are not the planned chunk's (1 rows, 1 planned; row 0: ..."
    """
    problem = column_problem(df, space.schema)
    if problem:
        return problem
    if ids is not None and df["sample_id"].tolist() != ids:
        got = df["sample_id"].tolist()
        first = next((i for i, (a, b) in enumerate(zip(got, ids)) if a != b), min(len(got),
                                                                                   len(ids)))
        return (f"its sample ids are not the planned chunk's ({len(got)} rows, {len(ids)} "
                f"planned; row {first}: {got[first] if first < len(got) else None!r} where the "
                f"plan has {ids[first] if first < len(ids) else None!r})")
    msgs = row_problems(df, space)
    bad = np.flatnonzero(msgs != "")
    if len(bad):
        i = int(bad[0])
        return (f"row {i} (sample_id {df['sample_id'].iloc[i]!r}): {msgs[i]}"
                + (f"; {len(bad)} of {len(df)} rows have problems" if len(bad) > 1 else ""))
    return ""


def plan_mismatch(df: pd.DataFrame, want: pd.DataFrame,
                  schema: DatasetSchema = _POPPET) -> str:
    """'' when the design columns of `df` are the planned ones of `want` (same length).

    Parameters
    ----------
    df : pandas.DataFrame
        A part's rows.
    want : pandas.DataFrame
        The plan's rows of that chunk, as many.
    schema : DatasetSchema
        The valve type's schema (default: the poppet's).

    Returns
    -------
    str
        '' or the first differing value (numbers compared to a relative 1e-12).

    Examples
    --------
    >>> import pandas as pd
    >>> from data_gen.sampling import design_frame
    >>> from data_gen.verify import plan_mismatch
    >>> want = design_frame(pd.DataFrame({"flow_lpm": [3.0, 9.0]}))
    >>> got = want.assign(flow_lpm=[3.0, 8.0])
    >>> plan_mismatch(got, want)
    'row 1: flow_lpm=8.0 where the plan has 9.0'
    """
    for k in schema.design_columns:
        a, b = df[k].to_numpy(), want[k].to_numpy()
        if k in schema.options:
            diff = a != b
        else:
            a, b = a.astype(float), b.astype(float)
            diff = ~(np.abs(a - b) <= 1e-12 * np.maximum(np.abs(b), 1e-300))
        if diff.any():
            i = int(np.flatnonzero(diff)[0])
            return f"row {i}: {k}={_py(a[i])!r} where the plan has {_py(b[i])!r}"
    return ""


__all__ = ["SPLITS", "PLANNED_PART", "EXTRA_PART", "REQUIRED_COLUMNS", "KNOWN_COLUMNS",
           "TEXT_COLUMNS", "BOOL_COLUMNS", "NULLABLE", "part_kind", "sample_ids", "chunk_ids",
           "Space", "column_problem", "row_problems", "part_problem", "plan_mismatch"]
