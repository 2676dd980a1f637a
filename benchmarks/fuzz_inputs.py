"""The API inputs of the fuzz campaign (benchmarks/fuzz_campaign.py): each generator yields
Cases, each a distinct input with its oracle. A case either raises (a WorkbenchError is a clear
error, anything else unclear) or returns a result that `check` judges: '' when it agrees with
the input, else why it is a silent wrong result. `valid=True` marks inputs that must succeed
(a refusal is over-strict), `valid=False` inputs that must be refused (unless `check` accepts
how the result handled them, e.g. a row with an invalid_design status)."""
from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rom.design import (
    DESIGN_COLUMNS,
    FIELD_BY_NAME,
    OPTION_FIELDS,
    validation_messages,
)


@dataclass
class Case:
    group: str
    label: str  # the input, readable; distinct per case
    run: Callable[[], Any] | None = None  # API: the call
    argv: list[str] | None = None  # CLI: the poppet arguments
    valid: bool | None = None  # True: must succeed; False: must be refused (or handled)
    check: Callable[[Any], str] | None = None  # '' when the result agrees with the input
    setup: Callable[[Path], None] | None = None  # CLI: prepares the case's ARTIFACTS_DIR
    timeout: float = 120.0


@dataclass
class Context:
    root: Path  # artifacts with a tiny dataset "default" and a promoted model "default"
    scratch: Path  # a folder for the cases' own copies
    _wb: Any = None

    @property
    def wb(self):
        if self._wb is None:
            from rom import Workbench

            self._wb = Workbench.load(root=self.root, device="cpu")
        return self._wb


NASTY = [math.nan, math.inf, -math.inf, -1.0, 0.0, -0.0, 5e-324, 1e300, -1e300, 10**400, True,
         False, None, "2.5", "1_5", "", "nan", b"1", 1j, complex(2, 0), np.complex64(1.8 + 0.5j),
         np.complex64(2.0), np.bool_(True), np.float32(1.5), np.int64(3), np.array(2.0),
         np.array([2.0]), [1.8], (1.8,), {"v": 1}, Decimal("2.0"), Fraction(9, 5), object()]


def is_real_in(v, lo, hi, lo_open=False) -> bool:
    """The oracle's own idea of a valid number (not rom.errors.number_option)."""
    if v is None or isinstance(v, (bool, np.bool_, str, bytes, complex, np.complexfloating,
                                   list, tuple, dict)):
        return False
    if not isinstance(v, (int, float, np.integer, np.floating)):
        return False  # the documented rule: int, float, a numpy integer or float scalar
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        return False
    return math.isfinite(x) and (lo < x if lo_open else lo <= x) and x <= hi


def valid_cell(name, v) -> bool:
    if name in OPTION_FIELDS:
        return isinstance(v, str) and v in OPTION_FIELDS[name][1]
    f = FIELD_BY_NAME[name]
    return is_real_in(v, f.lo, f.hi, f.lo_open) and (not f.integer or float(v).is_integer())


def valid_design(values: dict) -> bool:
    """Every cell valid and the combination one the model accepts (the cross checks)."""
    if not all(valid_cell(k, v) for k, v in values.items() if k in DESIGN_COLUMNS):
        return False
    from rom import Design

    row = {**Design().to_dict(), **{k: v if k in OPTION_FIELDS else float(v)
                                    for k, v in values.items()}}
    cols = {k: np.array([v], dtype=object if k in OPTION_FIELDS else float)
            for k, v in row.items()}
    return validation_messages(cols)[0] == ""


def plausible(name: str, rng: random.Random) -> list:
    """Values of a design parameter: the nominal, its bounds, inside, just outside."""
    f = FIELD_BY_NAME[name]
    lo = f.lo if math.isfinite(f.lo) else -1e3
    hi = f.hi if math.isfinite(f.hi) else 1e3
    vals = [f.default, hi, lo + (hi - lo) * rng.random(), hi * 1.001 + 0.001, lo - 0.001]
    vals += [] if f.lo_open else [lo]
    return [float(round(v)) if f.integer else v for v in vals] + ([2.5] if f.integer else [])


def cell(name: str, rng: random.Random):
    if name in OPTION_FIELDS:
        return rng.choice([*OPTION_FIELDS[name][1], "Skydrol", 3, None])
    return rng.choice(plausible(name, rng) * 2 + NASTY)


def _ok(cond: bool, why: str) -> str:
    return "" if cond else why


# ---- designs ------------------------------------------------------------------------------
def design_keywords(ctx: Context, rng: random.Random):
    from rom import Design

    for name in [*DESIGN_COLUMNS, "orifice_diam_mm", "ORIFICE_DIAMETER_MM"]:
        pool = (plausible(name, rng) if name in FIELD_BY_NAME else [1.0]) + NASTY
        if name in OPTION_FIELDS:
            pool = [*OPTION_FIELDS[name][1], "Skydrol", "", 3, None, True]
        for v in pool:
            good = name in DESIGN_COLUMNS and valid_design({name: v})
            yield Case("design keyword", f"Design({name}={v!r})",
                       run=lambda n=name, v=v: Design(**{n: v}), valid=good,
                       check=lambda d, n=name, v=v: _ok(
                           getattr(d, n) == v if n in OPTION_FIELDS
                           else float(getattr(d, n)) == float(v), "the value changed"))


def design_dicts(ctx: Context, rng: random.Random):
    from rom import Design

    for _ in range(80):
        keys = rng.sample(DESIGN_COLUMNS, rng.randint(2, 4))
        d = {k: cell(k, rng) for k in keys}
        yield Case("design dict", f"Design.from_dict({d!r})", run=lambda d=d: Design.from_dict(d),
                   valid=valid_design(d))


# ---- frames through evaluate and predict ---------------------------------------------------
def random_frame(rng: random.Random):
    cols = rng.sample(DESIGN_COLUMNS, rng.randint(1, 3))
    n = rng.randint(1, 3)
    df = pd.DataFrame({c: pd.Series([cell(c, rng) for _ in range(n)], dtype=object)
                       for c in cols})
    extra = rng.choice([None] * 6 + ["orifice_diam_mm", "dup"])
    if extra == "dup":
        df = pd.concat([df, df[[cols[0]]]], axis=1)
    elif extra:
        df[extra] = 1.0
    return df, extra


def flabel(df) -> str:
    """A frame as its (column, values) pairs: a duplicated column stays visible."""
    return repr([(c, df.iloc[:, j].tolist()) for j, c in enumerate(df.columns)])


def frame_check(df, out) -> str:
    if list(out.index) != list(df.index):
        return "the index changed"
    for i in range(len(df)):
        status = out["status"].iloc[i]
        cells = {c: df[c].iloc[i] for c in df.columns}
        if not valid_design(cells) and status == "ok":
            return f"row {i} {cells} is invalid but got status ok"
        if status == "ok":
            for c, v in cells.items():
                same = out[c].iloc[i] == v if c in OPTION_FIELDS else \
                    float(out[c].iloc[i]) == float(v)
                if not same:
                    return f"row {i}: {c} echoes {out[c].iloc[i]!r} for {v!r}"
        elif not out["message"].iloc[i]:
            return f"row {i} failed without a message"
    return ""


def frames(ctx: Context, rng: random.Random):
    from rom import evaluate

    for _ in range(300):
        df, extra = random_frame(rng)
        yield Case("frame -> evaluate", f"evaluate(simulate=False) of {flabel(df)}"
                   f" {extra or ''}", run=lambda df=df: evaluate(df, simulate=False),
                   valid=False if extra else None,
                   check=lambda out, df=df: frame_check(df, out))


def predict_check(ctx, df, pred) -> str:
    from rom import evaluate

    out = evaluate(df, simulate=False)
    if list(pred.index) != list(df.index):
        return "the index changed"
    nan = pred["stability_margin_mean"].isna().to_numpy()
    reason = pred["invalid_reason"].to_numpy()
    ok = (out["status"] == "ok").to_numpy()
    if (~nan & ~ok).any():
        return "a row evaluate refuses was predicted"
    if any(not r for r in reason[nan]):
        return "a NaN prediction without a reason"
    ranges = ctx.wb.surrogate.features.ranges
    for i in np.flatnonzero(~nan):
        inside = all(lo - 1e-9 <= float(out[k].iloc[i]) <= hi + 1e-9
                     for k, (lo, hi) in ranges.items())
        fixed = all(out[k].iloc[i] == v if isinstance(v, str) else
                    abs(float(out[k].iloc[i]) - float(v)) <= 1e-9 * abs(float(v))
                    for k, v in ctx.wb.surrogate.features.fixed.items())
        if bool(pred["in_domain"].iloc[i]) != (inside and fixed):
            return f"row {i}: in_domain={pred['in_domain'].iloc[i]} contradicts the ranges"
        if (reason[i] == "") != (inside and fixed):
            return f"row {i}: invalid_reason {reason[i]!r} contradicts the domain"
    return ""


def predictions(ctx: Context, rng: random.Random):
    for _ in range(220):
        df, extra = random_frame(rng)
        yield Case("frame -> predict", f"wb.predict({flabel(df)}) {extra or ''}",
                   run=lambda df=df: ctx.wb.predict(df, warn=False),
                   valid=False if extra else None,
                   check=lambda p, df=df: predict_check(ctx, df, p))
    for v in ([{}], [{"flow_lpm": 15.0}], {"orifice_count": 6}, [], "nominal", None, 3,
              [{"orifice_diameter_mm": 2.0}, {"orifice_diameter_mm": -1}]):
        yield Case("query -> predict", f"wb.predict({v!r})", run=lambda v=v: ctx.wb.predict(v))


# ---- options ------------------------------------------------------------------------------
RANGES = {"t_end_s": (0.002, 10), "fs_hz": (20_000, 2e6), "free_run_s": (0.02, 10),
          "chunk_size": (1, 1_000_000), "transmission_loss_db": (-300, 300),
          "background_db": (-300, 300)}


def evaluate_options(ctx: Context, rng: random.Random):
    from rom import Design, evaluate

    for name, (lo, hi) in RANGES.items():
        for v in [lo, hi, (lo + hi) / 2, hi * 1.01 + 1, lo - 1, 2.5, *NASTY]:
            good = is_real_in(v, lo, hi) and (name != "chunk_size" or float(v).is_integer())
            yield Case("evaluate option", f"evaluate(Design(), simulate=False, {name}={v!r})",
                       run=lambda n=name, v=v: evaluate(Design(), simulate=False, **{n: v}),
                       valid=good)
    for name in ("hard_excitation", "transient", "method", "simulate"):
        for v in (1, 0, "yes", None, "fast", "reference", "rk4", np.bool_(False)):
            good = v in ("fast", "reference") if name == "method" else False
            yield Case("evaluate option", f"evaluate(Design(), {name}={v!r})",
                       run=lambda n=name, v=v: evaluate(Design(), **{"simulate": False, n: v}),
                       valid=good)


def solver_options(ctx: Context, rng: random.Random):
    from rom import Design, evaluate

    designs = [Design(), Design(orifice_diameter_mm=2.5)]
    run = dict(t_end_s=0.05, free_run_s=0.02, hard_excitation=False)
    ref = {}

    def verdicts(opts):
        out = evaluate(designs, solver_options=opts, **run)
        if "base" not in ref:
            ref["base"] = evaluate(designs, **run)["self_excited"].tolist()
        ok = out["status"] == "ok"
        if ok.any() and out.loc[ok, "self_excited"].tolist() != [
                ref["base"][i] for i in np.flatnonzero(ok)]:
            return f"self_excited {out['self_excited'].tolist()} != default {ref['base']}"
        return ""

    values = {"record_from": [5, 0.0101, math.nan, -1, 0.06, 0.01, "0", None],
              "tol": [1e-3, 0, -1, math.nan, 10, "x"], "threads": [1, 0, -3, 2.5, 10**6],
              "stepping": ["ros2", "ros34pw2", "euler", 3], "substeps": [4, 0, -1, 1.5],
              "max_substeps": [64, 0, -5], "bogus": [1]}
    for key, vals in values.items():
        for v in vals:
            opts = {key: v}
            yield Case("solver_options", f"evaluate([1.8, 2.5 mm], t_end_s=0.05, "
                       f"solver_options={opts!r})", run=lambda o=opts: verdicts(o),
                       check=lambda r: r, timeout=180)


def simulations(ctx: Context, rng: random.Random):
    from rom import Design, simulate

    args = [Design(), {"orifice_diameter_mm": 2.5}, {}, [Design()], (Design(),),
            [Design(), Design(orifice_diameter_mm=2.5)], "nominal", None, 1.8,
            pd.DataFrame([{"orifice_diameter_mm": 2.0}]), {"orifice_diameter_mm": -1}]
    for a in args:
        for t_end, fs in [(0.002, 50_000), (0, 50_000), (math.nan, 5e4), (0.002, 0),
                          (0.002, 1e12), ("0.002", 5e4), (np.complex64(0.002), 5e4),
                          (0.003, np.float32(40_000)), (11, 5e4), (0.002, True)]:
            good = isinstance(a, (Design, dict)) and valid_design(a if isinstance(a, dict)
                                                                  else {}) \
                and is_real_in(t_end, 0, 10, True) and is_real_in(fs, 1000, 2e6)

            def check(tr, t_end=t_end, fs=fs):
                n = int(round(float(t_end) * float(fs))) + 1
                return _ok(abs(len(tr.t) - n) <= 1 and abs(tr.t[-1] - float(t_end))
                           <= 1.5 / float(fs), f"{len(tr.t)} samples to {tr.t[-1]} s")

            yield Case("simulate", f"simulate({a!r}, t_end_s={t_end!r}, fs_hz={fs!r})",
                       run=lambda a=a, t=t_end, f=fs: simulate(a, t_end_s=t, fs_hz=f),
                       valid=good, check=check)


def transients(ctx: Context, rng: random.Random):
    from rom.transient import flow_step, opening_transient

    for _ in range(120):
        df, extra = random_frame(rng)
        def pick(good, bad):
            return rng.choice(good) if rng.random() < 0.75 else rng.choice(bad)

        rise = pick([0.0, 0.5], [2.0, -1, math.nan, "1", None, 5.0])
        dur = pick([1.0, 2.0], [0.5, 1e9, math.inf, "2", True])
        q = pick([None, None, 5.0], [-1.0, math.nan, "3", True, [1.0, 2.0], 1j])
        fs = pick([50_000.0], [0, 1e12, "x", math.nan])
        good = (not extra and is_real_in(rise, 0, 1e4) and is_real_in(dur, 1, 1e5)
                and float(rise) < float(dur) and is_real_in(fs, 1000, 2e6)
                and (q is None or is_real_in(q, 0, 1000)))

        def check(r, df=df):
            bad = [i for i in range(len(df))
                   if not valid_design({c: df[c].iloc[i] for c in df.columns})]
            return _ok(len(r.figures) == len(df) and all(
                r.figures["status"].iloc[i] == "invalid_design" for i in bad),
                "an invalid row was run")

        yield Case("transient", f"flow_step({flabel(df)}, to={q!r}, rise_ms={rise!r},"
                   f" duration_ms={dur!r}, fs_hz={fs!r}) {extra or ''}",
                   run=lambda df=df, q=q, r=rise, d=dur, f=fs: (
                       flow_step(df, 0.0, q, r, d, fs_hz=f) if q is not None
                       else opening_transient(df, r, d, fs_hz=f)),
                   valid=good, check=check, timeout=120)
