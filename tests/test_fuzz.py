"""Issue #24: a seeded property-based fuzz of the inputs a user (or a hostile tester) gives the
API: design keywords, frames of designs (evaluate and predict), the numeric options, simulate,
the transients and the map's arguments. Every call either raises a WorkbenchError (a clear
error) or returns a result that agrees with its input; never another exception, never an
invalid value used as if it were valid. A short form runs by default, the full one under
`--full` (make test-full); benchmarks/fuzz_campaign.py is the 2,000-input campaign."""
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

import rom
from rom import Design, evaluate
from rom.design import (
    DESIGN_COLUMNS,
    FIELD_BY_NAME,
    NUMERIC_FIELDS,
    OPTION_FIELDS,
    validation_messages,
)
from rom.errors import WorkbenchError

SEED = 20240
NASTY = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
    st.booleans(), st.text(max_size=4), st.none(), st.complex_numbers(max_magnitude=10),
    st.sampled_from([np.float32(1.5), np.int64(3), np.nan, -np.inf, "2.5", "1_5", b"x",
                     np.bool_(True), np.complex64(1.8 + 0.5j), [1.8], (1.8,), {"v": 1}]))


def _plausible(name: str):
    f = FIELD_BY_NAME[name]
    lo = f.lo if math.isfinite(f.lo) else -1e6
    hi = min(f.hi, max(lo, 0) + 1e6) if math.isfinite(f.hi) else max(lo, 0) + 1e6
    if f.integer:
        return st.integers(int(math.ceil(lo)), int(hi)).map(float)
    return st.floats(lo, hi, allow_nan=False)


def cell(name: str):
    """A cell of column `name`: usually a plausible value, often a nasty one."""
    if name in OPTION_FIELDS:
        return st.one_of(st.sampled_from(list(OPTION_FIELDS[name][1])), NASTY)
    if name in FIELD_BY_NAME:
        return st.one_of(_plausible(name), st.sampled_from([FIELD_BY_NAME[name].default]),
                         NASTY)
    return NASTY


def _runs(full: bool, short: int, long: int):
    return settings(max_examples=long if full else short, deadline=None, derandomize=False,
                    suppress_health_check=list(HealthCheck))


# The oracles' own idea of a valid number and cell (not rom.errors.number_option): one
# definition, shared with the fuzz campaign (benchmarks/fuzz_inputs.py).
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from fuzz_inputs import is_real_in as _is_real_in  # noqa: E402
from fuzz_inputs import valid_cell as _valid_cell  # noqa: E402


def test_fuzz_design_keywords(full):
    @_runs(full, 150, 2000)
    @seed(SEED)
    @given(field=st.sampled_from([*DESIGN_COLUMNS, "orifice_diam_mm", "ORIFICE_DIAMETER_MM"]),
           data=st.data())
    def run(field, data):
        value = data.draw(cell(field))
        try:
            d = Design(**{field: value})
        except WorkbenchError:
            if field in DESIGN_COLUMNS and _valid_cell(field, value):
                row = {**Design().to_dict(), field: value if field in OPTION_FIELDS
                       else float(value)}
                cols = {k: np.array([v], dtype=object if k in OPTION_FIELDS else float)
                        for k, v in row.items()}
                assert validation_messages(cols)[0], \
                    f"over-strict: Design({field}={value!r}) refused"
            return
        assert field in DESIGN_COLUMNS and _valid_cell(field, value), \
            f"silent wrong: Design({field}={value!r}) accepted"
        got = getattr(d, field)
        assert got == value if field in OPTION_FIELDS else float(got) == float(value)

    run()


@pytest.fixture(scope="module")
def quick_wb():
    """A stand-in champion in seconds: a GP on hybrid inputs of 40 designs of the default
    space, fitted to synthetic targets; the query path (features, domain, reasons) is the
    real one."""
    from data_gen.sampling import sample_designs
    from rom.config import load_config
    from rom.surrogate.features import FeatureSpec
    from rom.surrogate.gp import GPSurrogate
    from rom.surrogate.model import Surrogate
    from studies.workbench import Workbench

    cfg = load_config()
    spec = FeatureSpec.from_space("hybrid", cfg.space.to_dict())
    frame = sample_designs(cfg.space, 40, 3, "fuzz").drop(columns="sample_id")
    x, _, usable, _ = spec.transform(frame)
    x = x[usable]
    y = np.column_stack([np.tanh(x[:, 0] - 2.0), 60 + 10 * x[:, 1]])
    gp = GPSurrogate(max_points=40, max_iter=5).fit(x, y)
    return Workbench(Surrogate(spec, gp, "gp", ("stability_margin", "oaspl_worst_db")),
                     {"version": "fuzz", "dataset": {"name": "none"}}, "fuzz")


def frames():
    """Frames of 1-3 rows over 1-3 design columns, with a typo or a duplicate now and then."""
    @st.composite
    def build(draw):
        cols = draw(st.lists(st.sampled_from(DESIGN_COLUMNS), min_size=1, max_size=3,
                             unique=True))
        extra = draw(st.sampled_from([None, None, None, "orifice_diam_mm", "dup"]))
        n = draw(st.integers(1, 3))
        data = {c: [draw(cell(c)) for _ in range(n)] for c in cols}
        df = pd.DataFrame({c: pd.Series(v, dtype=object) for c, v in data.items()},
                          index=draw(st.sampled_from([None, [7, 3, 5][:n]])))
        if extra == "dup":
            df = pd.concat([df, df[[cols[0]]]], axis=1)
        elif extra:
            df[extra] = 1.0
        return df, extra
    return build()


def test_fuzz_frames_through_evaluate_and_predict(full, quick_wb):
    @_runs(full, 60, 600)
    @seed(SEED)
    @given(case=frames())
    def run(case):
        df, extra = case
        try:
            out = evaluate(df, simulate=False)
        except WorkbenchError as exc:
            assert extra, f"over-strict: evaluate refused a frame of known columns: {exc}"
            with pytest.raises(WorkbenchError):
                quick_wb.predict(df, warn=False)
            return
        assert not extra, "silent wrong: an unknown or duplicated column was accepted"
        assert list(out.index) == list(df.index)
        ok = (out["status"] == "ok").to_numpy()
        for i in range(len(df)):
            cells_ok = all(_valid_cell(c, df[c].iloc[i]) for c in df.columns)
            if not cells_ok:
                assert out["status"].iloc[i] == "invalid_design", \
                    f"silent wrong: row {i} {df.iloc[i].to_dict()} became {out['status'].iloc[i]}"
            if ok[i]:
                for c in df.columns:
                    v = df[c].iloc[i]
                    assert out[c].iloc[i] == v if c in OPTION_FIELDS else \
                        float(out[c].iloc[i]) == float(v), f"the echo of {c} differs"
            else:
                assert out["message"].iloc[i], "a failed row without a message"
        pred = quick_wb.predict(df, warn=False)
        assert list(pred.index) == list(df.index)
        nan = pred["stability_margin_mean"].isna().to_numpy()
        reason = pred["invalid_reason"].to_numpy()
        assert (nan[~ok]).all(), "a row evaluate refuses was predicted"
        assert all(reason[nan]), "a NaN prediction without a reason"
        assert all(r.startswith("extrapolation") for r in reason[~nan & (reason != "")])
        assert ((pred["in_domain"].to_numpy() | nan) == (~nan & (reason == "")) | nan).all()
        for c in NUMERIC_FIELDS:
            np.testing.assert_array_equal(pred[c].to_numpy(float)[ok],
                                          out[c].to_numpy(float)[ok])

    run()


OPTION_RANGES = {"t_end_s": (0.002, 10), "fs_hz": (20_000, 2e6), "free_run_s": (0.02, 10),
                 "chunk_size": (1, 1_000_000), "transmission_loss_db": (-300, 300),
                 "background_db": (-300, 300)}


def test_fuzz_numeric_and_flag_options_of_evaluate(full):
    @_runs(full, 80, 800)
    @seed(SEED)
    @given(name=st.sampled_from([*OPTION_RANGES, "simulate", "hard_excitation", "transient",
                                 "method"]),
           value=st.one_of(NASTY, st.floats(0.001, 1e4), st.sampled_from(["fast", "rk4"])))
    def run(name, value):
        if name == "simulate" and value is True:
            return  # valid: the full simulation, not what this test times
        try:
            evaluate(Design(), **{"simulate": False, name: value})
        except WorkbenchError:
            return
        if name in OPTION_RANGES:
            lo, hi = OPTION_RANGES[name]
            ok = _is_real_in(value, lo, hi) and (name != "chunk_size"
                                                 or float(value).is_integer())
        elif name == "method":
            ok = value in ("fast", "reference")
        else:
            ok = isinstance(value, bool)
        assert ok, f"silent wrong: evaluate({name}={value!r}) accepted"

    run()


def _design_arg():
    return st.sampled_from([Design(), {"orifice_diameter_mm": 2.5}, {}, [Design()],
                            [Design(), Design(orifice_diameter_mm=2.5)], (Design(),),
                            "orifice_diameter_mm=2.5", None, 1.8,
                            pd.DataFrame([{"orifice_diameter_mm": 2.0}])])


def test_fuzz_simulate(full):
    t_end = st.one_of(st.floats(5e-4, 3e-3), st.floats(max_value=0.0), st.floats(min_value=10.01),
                      NASTY.filter(lambda v: not _is_real_in(v, 0, 10, lo_open=True)))
    fs = st.one_of(st.floats(1000, 60_000), st.floats(max_value=999.0),
                   st.floats(min_value=2.01e6), NASTY.filter(lambda v: not _is_real_in(
                       v, 1000, 2e6)))

    @_runs(full, 40, 300)
    @seed(SEED)
    @given(design=_design_arg(), t_end_s=t_end, fs_hz=fs)
    def run(design, t_end_s, fs_hz):
        try:
            tr = rom.simulate(design, t_end_s=t_end_s, fs_hz=fs_hz)
        except WorkbenchError:
            return
        assert isinstance(design, (Design, dict)), f"simulate took {design!r}"
        assert _is_real_in(t_end_s, 0, 10, lo_open=True) and _is_real_in(fs_hz, 1000, 2e6)
        n = int(round(float(t_end_s) * float(fs_hz))) + 1
        assert abs(len(tr.t) - n) <= 1 and tr.states.shape == (len(tr.t), 5)
        assert abs(tr.t[-1] - float(t_end_s)) <= 1.5 / float(fs_hz)

    run()


def test_fuzz_transients(full):
    from rom.transient import flow_step, opening_transient

    small = st.floats(1.0, 3.0)
    bad = NASTY.filter(lambda v: not _is_real_in(v, 0, 1e5))

    @_runs(full, 30, 250)
    @seed(SEED)
    @given(case=frames(), rise=st.one_of(st.floats(0, 0.5), bad, st.floats(3.5, 10)),
           duration=st.one_of(small, bad), q=st.one_of(st.none(), st.floats(0, 12), NASTY),
           fs=st.one_of(st.just(50_000.0), NASTY))
    def run(case, rise, duration, q, fs):
        df, extra = case
        try:
            r = (flow_step(df, 0.0, q, rise, duration, fs_hz=fs) if q is not None
                 else opening_transient(df, rise, duration, fs_hz=fs))
        except WorkbenchError:
            return
        assert not extra
        assert _is_real_in(rise, 0, 1e4) and _is_real_in(duration, 1, 1e5)
        assert float(rise) < float(duration)
        assert _is_real_in(fs, 1000, 2e6), f"silent wrong: fs_hz={fs!r} accepted"
        assert q is None or _is_real_in(q, 0, 1e6), f"silent wrong: flow_to_lpm={q!r}"
        assert len(r.figures) == len(df) and r.y.shape[:2] == (len(df), len(r.t))
        bad_rows = [i for i in range(len(df))
                    if not all(_valid_cell(c, df[c].iloc[i]) for c in df.columns)]
        assert all(r.figures["status"].iloc[i] == "invalid_design" for i in bad_rows)

    run()


def test_fuzz_map_arguments(full):
    from studies.analyses import stability_map

    names = st.sampled_from([*NUMERIC_FIELDS[:6], "flow_lpm", "fluid", "orifice_diam", ""])
    rng = st.one_of(st.none(), st.tuples(st.floats(-5, 30), st.floats(-5, 30)),
                    st.just((4.0, 9.5)),
                    st.tuples(NASTY, NASTY), NASTY)
    grid = st.one_of(st.integers(-1, 5), st.tuples(st.integers(1, 4), st.integers(1, 4)),
                     NASTY)

    @_runs(full, 40, 400)
    @seed(SEED)
    @given(x=names, y=names, xr=rng, yr=rng, grid=grid)
    def run(x, y, xr, yr, grid):
        try:
            r = stability_map(x, y, grid=grid, x_range=xr, y_range=yr, write=False)
        except WorkbenchError:
            return
        assert x != y and x in NUMERIC_FIELDS and y in NUMERIC_FIELDS
        t = r.table
        for name, given_range in ((x, xr), (y, yr)):
            f = FIELD_BY_NAME[name]
            assert t[name].between(f.lo, f.hi).all(), f"silent wrong: {name} leaves its range"
            if given_range is not None:
                lo, hi = sorted(float(v) for v in given_range)
                assert np.isclose(t[name].min(), lo) and np.isclose(t[name].max(), hi)
        m = t["stability_margin"].to_numpy(float)
        counted = ~t["on_stop"].to_numpy(bool) & np.isfinite(m)
        want = float(np.mean(m[counted] > 0)) if counted.any() else 0.0
        assert np.isclose(r.summary["stable_fraction"], want), "invalid points counted"
        valid = evaluate(t[[x, y]], simulate=False)["status"] == "ok"
        assert t.loc[~valid.to_numpy(), "stability_margin"].isna().all()

    run()
