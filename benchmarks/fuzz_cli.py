"""The fuzz campaign's command-line inputs: `poppet ...` run in a subprocess with its own
ARTIFACTS_DIR (benchmarks/fuzz_campaign.py). A Case's `argv` follows `poppet`; `setup(folder)`
prepares that folder (the tiny dataset and model, tampered or not); `check(proc)` judges a run
that exited 0.

CONFIG_GENERATORS is the place for the config and `--set` inputs: a generator is
`def gen(ctx, rng) -> Iterable[Case]`; append it to the list and the campaign runs it (each
case: argv, valid=True/False/None, check on the CompletedProcess)."""
from __future__ import annotations

import json
import math
import random
import shutil
import tomllib
from pathlib import Path

from fuzz_inputs import Case, Context
from fuzz_studies import TAMPER

QUICK = ["--set", "simulation.t_end_s=0.01", "--set", "simulation.free_run_s=0.02",
         "--set", "dataset.chunk_size=2"]
ONE_POINT = ["--flow", "7", "--temp", "40", "--ripple", "600"]


def _with(ctx: Context, what: tuple[str, ...] = ("datasets", "models"), tamper=None):
    def setup(folder: Path):
        for w in what:
            shutil.copytree(ctx.root / w, folder / w)
        if tamper is not None:
            tamper(folder / "datasets" / "default")
    return setup


def _out_has(text: str, why: str):
    return lambda proc: "" if text in proc.stdout + proc.stderr else why


def cli_designs(ctx: Context, rng: random.Random):
    def design_file(folder: Path):
        from rom import Design

        Design(orifice_diameter_mm=2.2).to_toml(folder / "d.toml")
        (folder / "bare.toml").write_text("orifice_diameter_mm = 2.2\n")
        (folder / "bad.toml").write_text("orifice_diameter_mm = [\n")
        (folder / "typo.toml").write_text("orifice_diamter_mm = 2.2\n")

    args = {"nominal": True, "orifice_diameter_mm=2.5": True,
            "orifice_diameter_mm=2.5,flow_lpm=9": True, "d.toml": True, "bare.toml": None,
            "orifice_diameter_mm=1_5": False, "=2.5": False,
            "orifice_diam_mm=2": False, "orifice_diameter_mm=nan": False,
            "orifice_diameter_mm=inf": False, "orifice_diameter_mm=-1": False,
            "orifice_diameter_mm=2.5,,flow_lpm=9": False, "orifice_count=4.5": False,
            "orifice_diameter_mm=2.5,orifice_diameter_mm=2.0": False, "fluid=water": False,
            "flow_lpm=1e400": False, "missing.toml": False, "bad.toml": False,
            "typo.toml": False, "orifice_diameter_mm=0x10": False, " ": False,
            "orifice_diameter_mm=2.5;rm -rf /": False, "seat_diameter_mm=9": False}
    for a, good in args.items():
        yield Case("cli check design", f"poppet check {a!r} (1 envelope point)",
                   argv=["check", a, *ONE_POINT, "--name", "c"], valid=good,
                   setup=design_file, timeout=240)
    for opt, vals in (("--flow", ["-1", "nan", "0", "1e9", "x"]), ("--temp", ["500", "-inf"]),
                      ("--ripple", ["0", "-600", "nan"])):
        for v in vals:
            argv = ["check", "nominal", *ONE_POINT]
            argv[argv.index(opt) + 1] = v
            yield Case("cli check envelope", f"poppet check nominal {opt} {v}", argv=argv,
                       valid=False, timeout=240)


def cli_maps(ctx: Context, rng: random.Random):
    names = ["orifice_diameter_mm", "flow_lpm", "spring_rate_n_per_mm", "fluid", "orifice_diam"]
    for _ in range(45):
        x, y = rng.choice(names), rng.choice(names)
        extra = []
        for opt, pool in (("--x-range", [["1", "3"], ["-1", "3"], ["3", "1"], ["nan", "2"],
                                          ["1", "1e9"]]),
                          ("--grid", [["3"], ["0"], ["3", "2"], ["1.5"], ["-3"], ["402"]]),
                          ("--source", [["rom"], ["surrogate"], ["bogus"]])):
            if rng.random() < 0.5:
                extra += [opt, *rng.choice(pool)]
        text = " ".join(extra)
        good = (x != y and "fluid" not in (x, y) and "orifice_diam" not in (x, y)
                and not any(b in text for b in ("-1 3", "3 1", "nan", "1e9", "--grid 0", "1.5",
                                                "-3", "402", "bogus")))
        yield Case("cli map", f"poppet map {x} {y} {text}", argv=["map", x, y, *extra,
                                                                   "--name", "m"],
                   valid=good or None, setup=_with(ctx), timeout=240)


def cli_dataset(ctx: Context, rng: random.Random):
    cases = [(["--n", "3", "--name", "ok", "--in-process"], True),
             (["--n", "3", "--name", "w", "--workers", "-1"], False),
             (["--n", "3", "--name", "w", "--workers", "2.5", "--in-process"], False),
             (["--n", "0", "--in-process"], False), (["--n", "-5", "--in-process"], False),
             (["--n", "x"], False), (["--n", "1e3"], False), (["--n", "10000000000"], False),
             (["--name", "..", "--n", "3"], False), (["--name", "a/b", "--n", "3"], False),
             (["--name", "", "--n", "3"], False), (["--name", "x" * 200, "--n", "3"], False),
             (["--seed", "-1", "--n", "3", "--in-process"], False),
             (["--seed", str(2**70), "--n", "3", "--in-process"], False),
             (["--scheduler", "tcp://127.0.0.1:1", "--n", "3"], False),
             (["--n", "3", "--overwrite", "--in-process"], True),
             (["--n", "3", "--in-process", "--set", "dataset.holdout_fraction=1.5"], False),
             (["--n", "3", "--in-process", "--set", "simulation.t_end_s=nan"], False),
             (["--n", "3", "--in-process", "--set", "space.flow_lpm={ lo = 9, hi = 3 }"], False),
             (["--n", "3", "--in-process", "--set", "space.orifice_diameter_mm=55"], False),
             (["--n", "3", "--in-process", "--set", "dataset.chunk_size=0"], False)]
    for argv, good in cases:
        yield Case("cli dataset", "poppet dataset " + " ".join(argv) + " (quick)",
                   argv=["dataset", *QUICK, *argv], valid=good, timeout=240)
    yield Case("cli dataset", "poppet dataset --overwrite over tampered parts (quick)",
               argv=["dataset", *QUICK, "--n", "3", "--in-process", "--overwrite"],
               valid=True, setup=_with(ctx, ("datasets",), TAMPER["unlisted train-x-evil"]),
               timeout=240)


def cli_train_tampered(ctx: Context, rng: random.Random):
    keep = [k for k in TAMPER if "re-hashed" in k and "out of scope" not in k][:8] + [
        "foreign train-00099 (margin 9.9, 50 rows)", "unlisted train-x-evil", "deleted part",
        "truncated part"]
    for label in keep:
        yield Case("cli train tampered", f"poppet train after: {label}",
                   argv=["train", "--set", "training.compare=['ensemble:params']",
                         "--set", "training.inputs='params'", "--set", "training.epochs=5"],
                   valid=False, setup=_with(ctx, ("datasets",), TAMPER[label]), timeout=300)


def cli_model(ctx: Context, rng: random.Random):
    for d, inside in (("nominal", True), ("flow_lpm=15", False), ("orifice_count=6", False),
                      ("orifice_diameter_mm=2.5", True), ("spool_mass_g=1000", False)):
        yield Case("cli spectrum", f"poppet spectrum {d} --no-simulate",
                   argv=["spectrum", d, "--no-simulate", "--name", "s"], valid=True,
                   setup=_with(ctx), check=None if inside else _out_has(
                       "extrapolates", "an extrapolation without a visible warning"))
    for opt, v in (("--flow", "-1"), ("--flow", "nan"), ("--temp", "1e9")):
        yield Case("cli spectrum", f"poppet spectrum nominal --no-simulate {opt} {v}",
                   argv=["spectrum", "nominal", "--no-simulate", opt, v], valid=False,
                   setup=_with(ctx))
    for n, method, good in (("8", "sobol", True), ("6", "sobol", False), ("0", "morris", False),
                            ("-4", "sobol", False), ("8.0", "sobol", False),
                            ("1099511627776", "sobol", False), ("8", "morris", True)):
        yield Case("cli sensitivity", f"poppet sensitivity --n {n} --method {method}",
                   argv=["sensitivity", "--n", n, "--method", method, "--name", "s"],
                   valid=good, setup=_with(ctx))
    for target in ("stability_margin", "bogus", "p_hard"):
        yield Case("cli sensitivity", f"poppet sensitivity --n 8 --target {target}",
                   argv=["sensitivity", "--n", "8", "--target", target], setup=_with(ctx))
    for n, verify, sets in (("20", "0", []), ("5", "0", []), ("20", "-1", []),
                            ("1000000000000", "0", []), ("20", "0", [
                                "--set", "tolerances.orifice_diameter_mm={ abs = -1 }"]),
                            ("20", "0", ["--set", "tolerances.orifice_count={ abs = 1 }"]),
                            ("20", "0", ["--set", "tolerances.bogus_mm={ abs = 1 }"])):
        yield Case("cli tolerance", f"poppet tolerance nominal --n {n} --verify {verify} "
                   + " ".join(sets), argv=["tolerance", "nominal", "--n", n, "--verify",
                                           verify, *ONE_POINT, *sets],
                   valid=True if (n, verify, sets) == ("20", "0", []) else None,
                   setup=_with(ctx), timeout=240)


def cli_misc(ctx: Context, rng: random.Random):
    for argv, good in ((["describe", "design"], True), (["describe", "outputs"], True),
                       (["describe", "bogus"], False), (["where"], True), (["--version"], True),
                       (["bogus"], False), ([], False), (["config"], True),
                       (["config", "--json"], True), (["config", "--config", "missing.toml"],
                                                      False),
                       (["train"], False), (["spectrum", "nominal"], False),
                       (["paper", "--out", "/proc/forbidden"], False)):
        yield Case("cli misc", "poppet " + " ".join(argv), argv=argv, valid=good,
                   timeout=240)


# ---- config and --set ---------------------------------------------------------------------
def _resolved_check(key: str, text: str):
    """rc 0 of `poppet config --set key=text --json`: the resolved value must be the TOML
    value given (not converted: [true] is not [1.0]), and finite."""
    def check(proc):
        try:
            want = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            want = text
        got = json.loads(proc.stdout)
        for part in key.split("."):
            if not isinstance(got, dict) or part not in got:
                return f"{key} is not in the resolved config"
            got = got[part]
        if isinstance(want, float) and not math.isfinite(want):
            return f"{key} = {text} accepted (not finite)"
        if isinstance(want, bool) != isinstance(got, bool) or (
                isinstance(want, list) and any(isinstance(a, bool) != isinstance(b, bool)
                                               for a, b in zip(want, got or []))):
            return f"{key} = {text} became {got!r}"
        return ""
    return check


CONFIG_PROBES = [
    ("analyses.noise_limit_db", "nan"), ("spec.noise_limit_db", "nan"),
    ("search.flow_lpm", "[true]"), ("search.flow_lpm", "[]"), ("search.flow_lpm", "[-1.0]"),
    ("search.p_in_max_mpa", "nan"), ("search.k_std", "nan"), ("search.k_std", "-2"),
    ("search.min_yield", "0.5"), ("search.min_yield", "1.5"), ("search.top_k", "0"),
    ("search.n_trials", "0"), ("search.margin_source", '"bogus"'), ("spec.p_hard_max", "5"),
    ("search.objective", '"band:800-200"'), ("search.objective", '"bogus"'),
    ("search.parameters", '["flow_lpm"]'), ("search.objective_quantile", "2"),
    ("training.hidden", "[0]"), ("training.hidden", "[200000, 200000]"), ("training.lr", "0"),
    ("training.lr", "nan"), ("training.batch_size", "-5"), ("training.batch_size", "0"),
    ("training.patience", "-1"), ("training.gp_max_iter", "-1"), ("training.members", "0"),
    ("training.model_name", '"../m"'), ("training.targets", '["bogus"]'),
    ("training.inputs", '"bogus"'), ("nightly.boundary_fraction", "5.0"),
    ("nightly.main_metric", '"bogus.rmse"'), ("nightly.n", "-1"), ("nightly.pool", "0"),
    ("dataset.workers", "-1"), ("dataset.n", "1e3"), ("dataset.n", "true"),
    ("dataset.name", '"a\\nb"'), ("dataset.seed", "-1"), ("dataset.holdout_fraction", "1.0"),
    ("simulation.method", '"rk4"'), ("simulation.t_end_s", "inf"),
    ("space.flow_lpm", "{ lo = 2, hi = 2 }"), ("space.flow_lpm", "{ lo = -1, hi = 3 }"),
    ("space.orifice_count", "4.5"), ("space.fluid", '"water"'), ("space.flow_lpm", '"7"'),
    ("tolerances.orifice_diameter_mm", "{ abs = 1.5 }"),
    ("tolerances.orifice_diameter_mm", "{ abs = -0.1 }"),
    ("tolerances.orifice_diameter_mm", '{ rel = 0.1, dist = "cauchy" }'),
    ("tolerances.orifice_count", "{ abs = 1 }"), ("analyses.tolerance_samples", "0"),
    ("analyses.verify_samples", "-1"), ("spec.regulation_pct", "nan"), ("spec.reference", '"x"'),
    ("dataset.n", "200"), ("training.hidden", "[64, 64]"), ("search.k_std", "1.5"),
    ("spec.rated_flow_lpm", "7.5"), ("dataset.name", '"ok-name"'),
]
GOOD_PROBES = {("dataset.n", "200"), ("training.hidden", "[64, 64]"), ("search.k_std", "1.5"),
               ("spec.rated_flow_lpm", "7.5"), ("dataset.name", '"ok-name"'),
               ("search.min_yield", "0.5")}


def config_probes(ctx: Context, rng: random.Random):
    for key, text in CONFIG_PROBES:
        good = (key, text) in GOOD_PROBES
        yield Case("cli config --set", f"poppet config --set {key}={text} --json",
                   argv=["config", "--set", f"{key}={text}", "--json"],
                   valid=good or None, check=_resolved_check(key, text))
    yield Case("cli config --set", "poppet config --set 'dataset.name=\"a<newline>b\"'",
               argv=["config", "--set", 'dataset.name="a\nb"', "--json"], valid=False)
    for argv in (["search", "--trials", "0"], ["search", "--trials", "-1"],
                 ["search", "--objective", "band:800-200"], ["search", "--study", "../x"],
                 ["search", "--set", "search.top_k=0"], ["search", "--set", "search.k_std=nan"],
                 ["search", "--storage", "bogus://x"],
                 ["nightly", "--n", "-1"], ["nightly", "--set", "nightly.boundary_fraction=5.0"],
                 ["train", "--set", "training.hidden=[0]"], ["train", "--set", "training.lr=0"],
                 ["train", "--set", "training.model_name='../m'"]):
        yield Case("cli settings", "poppet " + " ".join(argv), argv=argv, valid=False,
                   setup=_with(ctx), timeout=300)


CLI_GENERATORS = [cli_designs, cli_maps, cli_dataset, cli_train_tampered, cli_model, cli_misc]
# The config and --set inputs: append generators here (see the module docstring).
CONFIG_GENERATORS = [config_probes]
