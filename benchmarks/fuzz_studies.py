"""The fuzz campaign's inputs to the analyses and to the stored artifacts: map, sensitivity,
tolerance, spectrum and check arguments; tampered datasets and tampered model folders
(benchmarks/fuzz_campaign.py runs them; Case and the oracles are in fuzz_inputs)."""
from __future__ import annotations

import hashlib
import json
import math
import random
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
from fuzz_inputs import Case, Context, _ok, is_real_in

from rom.design import FIELD_BY_NAME, NUMERIC_FIELDS


def maps(ctx: Context, rng: random.Random):
    from rom import evaluate
    from studies.analyses import stability_map

    names = [*NUMERIC_FIELDS[:8], "flow_lpm", "fluid", "orifice_diam", ""]
    ranges = [None, None, (1.0, 3.0), (3.0, 1.0), (-1, 3), (0, 2), (math.nan, 2), (1, math.inf),
              ("1", "2"), (1,), 5, (1.5, 1.5), (2, 60), (4.0, 9.5)]
    grids = [3, (3, 2), 1, 0, 0.0, -2, True, "3", (2, 2, 2), 402, None]
    for _ in range(170):
        good = rng.random() < 0.6  # mostly inputs that reach the oracle
        x, y = rng.sample(names[:9], 2) if good else (rng.choice(names), rng.choice(names))
        xr = rng.choice(ranges[:3] + [(4.0, 9.5)] if good else ranges)
        yr = rng.choice(ranges[:3] if good else ranges)
        grid = rng.choice(grids[:2] if good else grids)
        source = rng.choice(["rom"] * 5 + ["surrogate"] + ([] if good else ["bogus"]))

        def check(r, x=x, y=y, xr=xr, yr=yr):
            t = r.table
            for name, given in ((x, xr), (y, yr)):
                f = FIELD_BY_NAME[name]
                if not t[name].between(f.lo, f.hi).all():
                    return f"{name} leaves its valid range"
                if given is not None and not (np.isclose(t[name].min(), min(given))
                                              and np.isclose(t[name].max(), max(given))):
                    return f"{name} spans {t[name].min()}..{t[name].max()}, not {given}"
            ok = (evaluate(t[[x, y]], simulate=False)["status"] == "ok").to_numpy()
            if (~ok).any() and not t.loc[~ok, "stability_margin"].isna().all():
                return "invalid points have a margin"
            m = t["stability_margin"].to_numpy(float)
            counted = ~t["on_stop"].to_numpy(bool) & np.isfinite(m)
            want = float(np.mean(m[counted] > 0)) if counted.any() else 0.0
            return _ok(np.isclose(r.summary["stable_fraction"], want),
                       f"stable_fraction {r.summary['stable_fraction']} where the valid points "
                       f"off the stop give {want}")

        yield Case("map", f"stability_map({x!r}, {y!r}, source={source!r}, grid={grid!r}, "
                   f"x_range={xr!r}, y_range={yr!r})",
                   run=lambda x=x, y=y, s=source, g=grid, a=xr, b=yr: stability_map(
                       x, y, source=s, grid=g, x_range=a, y_range=b, write=False,
                       wb=ctx.wb if s == "surrogate" else None), check=check)


def analyses(ctx: Context, rng: random.Random):
    from rom import Design
    from studies.analyses import sensitivity, spectrum, tolerance

    for n in [4, 8, 6, 0, -8, 2**40, 8.0, "8", None, True, np.int64(8)]:
        for method in ("sobol", "morris", "bogus"):
            good = method != "bogus" and is_real_in(n, 4, 2**20) and float(n).is_integer() \
                and not isinstance(n, (str, float)) and (method == "morris"
                                                          or int(n) & (int(n) - 1) == 0)
            yield Case("sensitivity", f"sensitivity(n={n!r}, method={method!r})",
                       run=lambda n=n, m=method: sensitivity(ctx.wb, n=n, method=m,
                                                             write=False),
                       valid=good if n != 2**40 else False, timeout=60)
    for targets in (["stability_margin"], ["bogus"], [], "stability_margin", ["p_hard"], None):
        yield Case("sensitivity", f"sensitivity(targets={targets!r})",
                   run=lambda t=targets: sensitivity(ctx.wb, targets=t, n=8, write=False))
    tols = [None, {"orifice_diameter_mm": {"abs": 0.02}}, {"orifice_diameter_mm": {"abs": -1}},
            {"orifice_diameter_mm": {"rel": math.nan}}, {"orifice_count": {"abs": 1}},
            {"orifice_diameter_mm": {"abs": 1.5}}, {"bogus": {"abs": 1}},
            {"spring_rate_n_per_mm": {"rel": 0.05, "dist": "cauchy"}},
            {"return_volume_cm3": {"rel": 0.1}}, {"orifice_diameter_mm": 0.02}]
    env = {"flow_lpm": [7.0], "fluid_temp_c": [40.0], "ripple_freq_hz": [600.0]}
    for t in tols:
        for n in (20, 10**12, 5, "20"):
            def check(r, t=t):
                untrained = [k for k in (t or {}) if k not in ctx.wb.trained_ranges]
                text = json.dumps(r.summary, default=str)
                return _ok(all(k in text for k in untrained),
                           f"tolerance on {untrained} (held fixed in training) not flagged")

            yield Case("tolerance", f"tolerance(nominal, tolerances={t!r}, n={n!r})",
                       run=lambda t=t, n=n: tolerance(ctx.wb, Design(), t, n=n, envelope=env,
                                                      verify=0, write=False),
                       check=check, valid=False if n != 20 else None, timeout=60)
    for d in ({}, {"flow_lpm": 15.0}, {"orifice_count": 6}, {"orifice_diameter_mm": 2.5},
              {"orifice_diameter_mm": 20.0}, {"spool_mass_g": 1000.0}, {"orifice_diam": 2},
              "nominal", None, {"flow_lpm": math.nan}):
        def check(r, d=d):
            from studies.analyses.common import as_design

            inside = ctx.wb.predict(as_design(d), warn=False)["in_domain"].iloc[0]
            return _ok(inside or "warning" in r.summary, "an extrapolation without a warning")

        yield Case("spectrum", f"spectrum({d!r}, simulate=False)",
                   run=lambda d=d: spectrum(ctx.wb, d, simulate=False, write=False), check=check)
    for envelope in ({"flow_lpm": [7.0], "fluid_temp_c": [40.0], "ripple_freq_hz": [600.0]},
                     {"flow_lpm": [-1.0]}, {"flow_lpm": [math.nan]}, {"flow_lpm": []},
                     {"flow_lpm": [True]}, {"flow_lpm": "7"}, {"flw_lpm": [7.0]},
                     {"fluid_temp_c": [500.0]}, {"flow_lpm": 7.0}):
        from studies.analyses import check as check_design

        good = (envelope.get("flow_lpm") == [7.0] and len(envelope) == 3) or (
            None if envelope == {"flow_lpm": 7.0} else False)  # a scalar may mean one point
        yield Case("check", f"check(nominal, envelope={envelope!r})",
                   run=lambda e=envelope: check_design(Design(), e, write=False),
                   valid=good, timeout=300)


# ---- stored artifacts, tampered ---------------------------------------------------------------
def _copy(ctx: Context, what: str, label: str) -> Path:
    dest = ctx.scratch / hashlib.sha1(label.encode()).hexdigest()[:12]
    shutil.rmtree(dest, ignore_errors=True)
    shutil.copytree(ctx.root / what, dest / what, symlinks=True)
    return dest


def _rewrite(folder: Path, file: str, change, rehash: bool):
    from data_gen.store import table_bytes

    path = folder / "parts" / file
    df = change(pd.read_parquet(path))
    data = table_bytes(df)
    path.write_bytes(data)
    if rehash:
        man = json.loads((folder / "manifest.json").read_text())
        for e in man.get("parts", []) + man.get("extra_parts", []):
            if e["file"] == file:
                e["sha256"], e["rows"] = hashlib.sha256(data).hexdigest(), len(df)
        (folder / "manifest.json").write_text(json.dumps(man))


def _foreign(folder: Path, file: str, margin=9.9, rows=50):
    from data_gen.store import table_bytes

    df = pd.read_parquet(next((folder / "parts").glob("train-0*.parquet")))
    df = pd.concat([df] * (rows // len(df) + 1), ignore_index=True).iloc[:rows]
    df["sample_id"] = [f"train-0-{i:06d}" for i in range(900, 900 + rows)]
    df["stability_margin"] = margin
    (folder / "parts" / file).write_bytes(table_bytes(df))


def _set(col, value, row=0):
    def change(df):
        df[col] = df[col].astype(object) if isinstance(value, str) or value is None else df[col]
        df.loc[row, col] = value
        return df if not isinstance(value, str) else df.assign(**{col: df[col].astype(str)})
    return change


TAMPER = {
    "foreign train-00099 (margin 9.9, 50 rows)": lambda f: _foreign(f, "train-00099.parquet"),
    "unlisted train-x-evil": lambda f: _foreign(f, "train-x-evil.parquet", 0.5, 10),
    "unlisted evil.parquet": lambda f: _foreign(f, "evil.parquet", 0.5, 10),
    "reversed targets, re-hashed (out of scope)": lambda f: _rewrite(
        f, "train-00000.parquet", lambda d: d.assign(stability_margin=-d["stability_margin"]),
        True),
    "reversed targets": lambda f: _rewrite(
        f, "train-00000.parquet", lambda d: d.assign(stability_margin=-d["stability_margin"]),
        False),
    "truncated part": lambda f: (f / "parts" / "train-00000.parquet").write_bytes(
        (f / "parts" / "train-00000.parquet").read_bytes()[:100]),
    "deleted part": lambda f: (f / "parts" / "train-00000.parquet").unlink(),
    "manifest is a list": lambda f: (f / "manifest.json").write_text("[1]"),
    "manifest rows changed": lambda f: (f / "manifest.json").write_text(
        (f / "manifest.json").read_text().replace('"rows": ', '"rows": 1')),
}
for _col, _vals in (("stability_margin", [math.nan, math.inf]), ("oaspl_worst_db", [-math.inf]),
                    ("oaspl_proxy_db", ["loud"]), ("orifice_diameter_mm", [55.0, -1.0]),
                    ("hard_excited", [None]), ("flow_lpm", [math.nan]),
                    ("fluid", ["water"]), ("status", [None]), ("sample_id", [None])):
    for _v in _vals:
        for _rehash in (True, False):
            TAMPER[f"{_col}={_v!r} in an ok row{', re-hashed' if _rehash else ''}"] = (
                lambda f, c=_col, v=_v, h=_rehash: _rewrite(f, "train-00000.parquet",
                                                            _set(c, v), h))


FOLDER_LEVEL = {"foreign train-00099 (margin 9.9, 50 rows)", "unlisted train-x-evil",
                "unlisted evil.parquet", "manifest is a list", "manifest rows changed"}


def datasets(ctx: Context, rng: random.Random):
    from data_gen import load_dataset

    for label, tamper in TAMPER.items():
        for split in ("train", "holdout"):
            def run(label=label, tamper=tamper, split=split):
                root = _copy(ctx, "datasets", f"{label}/{split}")
                tamper(root / "datasets" / "default")
                return load_dataset("default", split, root=root / "datasets")

            scope = "out of scope" in label or (split == "holdout"
                                                and label not in FOLDER_LEVEL)
            yield Case("dataset tampered", f"load_dataset({split!r}) after: {label}", run=run,
                       valid=None if scope else False)


def _model_json(change):
    def tamper(folder: Path):
        meta = json.loads((folder / "model.json").read_text())
        change(meta)
        (folder / "model.json").write_text(json.dumps(meta))
        man = json.loads((folder / "manifest.json").read_text())
        man["files"]["model.json"] = hashlib.sha256((folder / "model.json").read_bytes()
                                                    ).hexdigest()
        (folder / "manifest.json").write_text(json.dumps(man))
    return tamper


def registries(ctx: Context, rng: random.Random):
    from rom import Workbench

    changes = {f"hyperparameters.{k}={v!r}": (k, v) for k, v in [
        ("hidden", [200000, 200000]), ("hidden", []), ("hidden", [0]), ("hidden", "big"),
        ("n_members", 10**9), ("n_members", 0), ("n_features_in", -1), ("n_targets", 10**6),
        ("seed", "x"), ("hidden", [64, 64])]}
    tampers = {label: _model_json(lambda m, k=k, v=v: m["hyperparameters"].__setitem__(k, v))
               for label, (k, v) in changes.items()}
    tampers.update({
        "targets=[]": _model_json(lambda m: m.__setitem__("targets", [])),
        "estimator='pickle'": _model_json(lambda m: m.__setitem__("estimator", "pickle")),
        "version folder is a symlink": None, "features.json garbage": None,
        "champion names ../x": None, "weights.pt replaced": None})
    for label, tamper in tampers.items():
        def run(label=label, tamper=tamper):
            root = _copy(ctx, "models", label)
            base = root / "models" / "default"
            vid = json.loads((base / "champion.json").read_text())["version"]
            folder = base / "versions" / vid
            if tamper is not None:
                tamper(folder)
            elif label.startswith("version folder"):
                shutil.move(folder, root / "outside")
                folder.symlink_to(root / "outside", target_is_directory=True)
            elif label.startswith("features"):
                (folder / "features.json").write_text('{"kind": "params"}')
                _rehash(folder, "features.json")
            elif label.startswith("champion"):
                (base / "champion.json").write_text('{"version": "../x"}')
            else:
                (folder / "weights.pt").write_bytes(b"\x80\x04K\x01.")
                _rehash(folder, "weights.pt")
            return Workbench.load(root=root, device="cpu")

        yield Case("model folder tampered", f"Workbench.load() after: {label}", run=run,
                   valid=False, timeout=60)


def _rehash(folder: Path, name: str):
    man = json.loads((folder / "manifest.json").read_text())
    man["files"][name] = hashlib.sha256((folder / name).read_bytes()).hexdigest()
    (folder / "manifest.json").write_text(json.dumps(man))
