"""The fuzz campaign's third round (benchmarks/fuzz_campaign.py runs them): the inputs of the
last hidden campaign's findings, each with its oracle; and KNOWN_ANSWERS, inputs whose
category is known, which the campaign classifies first: an oracle that calls a clear error
unclear, or misses a row's invalid_reason, fails them."""
from __future__ import annotations

import random
from pathlib import Path

from fuzz_inputs import Case, Context, _ok

from rom import Design


def _file(text: str | bytes, name: str = "d.toml"):
    def setup(folder: Path) -> None:
        path = folder / name
        path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return setup


def _tmp_file(ctx: Context, text: str | bytes, name: str) -> Path:
    ctx.scratch.mkdir(parents=True, exist_ok=True)
    path = ctx.scratch / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def third_round(ctx: Context, rng: random.Random):
    from rom import evaluate
    from rom.config import load_config
    from studies.analyses import sensitivity, stability_map, tolerance

    many = "[design]\n" + "".join(f"k{i}=1\n" for i in range(100_000))
    deep = "[design]\nx = " + "[" * 5000 + "]" * 5000 + "\n"
    bom = "\ufeff[design]\norifice_diameter_mm = 2.0\n".encode()
    for label, text, valid in (("100,000 keys", many, False), ("5000-deep array", deep, False),
                               ("a UTF-8 byte-order mark", bom, True)):
        path = _tmp_file(ctx, text, f"third-{len(label)}.toml")
        yield Case("design file", f"Design.from_toml({label})",
                   run=lambda p=path: Design.from_toml(p), valid=valid, timeout=10)
        yield Case("cli design file", f"poppet check {label}.toml",
                   argv=["check", "d.toml", "--flow", "7", "--temp", "40"],
                   setup=_file(text), valid=valid or None, timeout=120)
    wb = ctx.wb
    for seed in (-1, 2**32, 1.5, "x"):
        yield Case("seed", f"sensitivity(seed={seed!r})",
                   run=lambda s=seed: sensitivity(wb, seed=s, n=8, write=False), valid=False)
        yield Case("seed", f"tolerance(seed={seed!r})", valid=False,
                   run=lambda s=seed: tolerance(wb, Design(), seed=s, n=20, verify=0,
                                                write=False))
    yield Case("solver", "evaluate(solver_options={'threads': 'x'})", valid=False,
               run=lambda: evaluate(Design(), solver_options={"threads": "x"}, t_end_s=0.05,
                                    free_run_s=0.02, hard_excitation=False))
    for tol in ({"coulomb_friction_n": {"abs": 1}}, {"orifice_count": {"abs": 1}},
                {"orifice_count": {"abs": 0.5}}):
        yield Case("tolerance", f"tolerance({tol!r})", valid=False,
                   run=lambda t=tol: tolerance(wb, Design(), t, n=20, verify=0, write=False))

    def clipped(r):
        return _ok(any("leaves its valid range" in n for n in r.summary.get("notes", ())),
                   "a tolerance box beyond the field's range without a note")

    yield Case("tolerance", "tolerance({'seat_diameter_mm': {'abs': 5}})", check=clipped,
               run=lambda: tolerance(wb, Design(), {"seat_diameter_mm": {"abs": 5}}, n=20,
                                     verify=0, write=False))
    yield Case("map", "stability_map('orifice_count', ..., source='surrogate')", valid=False,
               run=lambda: stability_map("orifice_count", "orifice_diameter_mm",
                                         source="surrogate", wb=wb, grid=5, x_range=(1, 8),
                                         write=False))

    def whole(r):
        return _ok(set(r.table["orifice_count"]) == set(range(1, 9)),
                   "a map over orifice_count at counts that are not whole")

    yield Case("map", "stability_map('orifice_count', ..., x_range=(1, 8))", check=whole,
               run=lambda: stability_map("orifice_count", "orifice_diameter_mm", grid=11,
                                         x_range=(1, 8), write=False))
    for sets in (['training.targets=["stability_margin", "stability_margin"]'],
                 ["training.inputs=limit_cycle"], ['search.objective="band:800-200"'],
                 ["space.orifice_diameter_mm={lo=1}"], ["dataset.n.x=1"]):
        yield Case("config", f"load_config(--set {sets[0]})", valid=False,
                   run=lambda s=sets: load_config(None, s))
        yield Case("cli config", f"poppet config --set {sets[0]}", valid=False,
                   argv=["config", "--set", sets[0], "--json"])

    def seed_is_3(proc):
        return _ok('"seed": 3' in proc.stdout, "the seed of ';;'-separated --sets is not 3")

    yield Case("cli config", "poppet config --sets ';; dataset.seed=3 ;; ...;'",
               argv=["config", "--sets", ";; dataset.seed=3 ;; simulation.free_run_s=0.03 ;",
                     "--json"], valid=True, check=seed_is_3)
    yield Case("cli config", "poppet config --set space.orifice_diameter_mm=2 (fixed)",
               argv=["config", "--set", "space.orifice_diameter_mm=2", "--json"], valid=True)
    yield Case("cli train", "poppet train --set training.device='\"cuda:9\"'", valid=False,
               argv=["train", "--set", 'training.device="cuda:9"'])


# (case, the category it must get): run first; a miss means the oracles are wrong.
def known_answers(ctx: Context) -> list[tuple[Case, str]]:
    from concurrent.futures import ProcessPoolExecutor

    from rom import evaluate

    def child_error():
        with ProcessPoolExecutor(1) as pool:
            return pool.submit(Design, orifice_diameter_mm=-1.0).result()

    def bare():
        raise ValueError("a bare built-in error")

    return [
        (Case("known", "Design(orifice_diameter_mm=-1)",
              run=lambda: Design(orifice_diameter_mm=-1.0), valid=False), "clear error"),
        (Case("known", "a WorkbenchError raised in a child process", run=child_error,
              valid=False), "clear error"),
        (Case("known", "a bare ValueError", run=bare), "unclear error (traceback)"),
        (Case("known", "evaluate(nominal, simulate=False)", valid=True,
              run=lambda: evaluate(Design(), simulate=False)), "handled correctly"),
        (Case("known", "an invalid input accepted", run=lambda: 1, valid=False),
         "silent wrong result"),
        (Case("known", "evaluate of a frame with an invalid row: its status says why",
              run=lambda: evaluate([{"orifice_diameter_mm": -1.0}], simulate=False),
              valid=False), "clear error"),
        (Case("known", "a renamed summary key", run=lambda: {"yield": 0.5},
              check=lambda r: _ok(r["yield_ci"] is not None, "")), "silent wrong result"),
        (Case("known", "poppet describe design", argv=["describe", "design"], valid=True),
         "handled correctly"),
        (Case("known", "poppet check no-such.toml", argv=["check", "no-such.toml"],
              valid=False), "clear error"),
    ]
