"""Dataset generation: sampling, config errors, resume after SIGKILL, Dask on loopback."""
import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from data_gen import DatasetError, generate, load_dataset
from data_gen.sampling import sample_designs
from rom.config import load_config
from rom.design import DESIGN_COLUMNS
from rom.errors import ConfigError

QUICK = ["simulation.t_end_s=0.01", "simulation.free_run_s=0.02", "dataset.in_process=true"]


def quick_config(n=6, chunk=3, extra=()):
    return load_config(None, [*QUICK, f"dataset.n={n}", f"dataset.chunk_size={chunk}", *extra])


def test_same_seed_same_designs_different_seed_different():
    space = load_config().space
    a, b = sample_designs(space, 20, 7, "train"), sample_designs(space, 20, 7, "train")
    c = sample_designs(space, 20, 8, "train")
    pd.testing.assert_frame_equal(a, b)
    assert not a["orifice_diameter_mm"].equals(c["orifice_diameter_mm"])
    assert a["sample_id"].is_unique and list(a.columns[1:]) == list(DESIGN_COLUMNS)
    lo, hi = space.ranges["flow_lpm"].lo, space.ranges["flow_lpm"].hi
    assert a["flow_lpm"].between(lo, hi).all()
    # a Latin hypercube: one sample in each of the n strata of every range
    strata = ((a["flow_lpm"] - lo) / (hi - lo) * 20).astype(int)
    assert sorted(strata) == list(range(20))


@pytest.mark.parametrize("sets, match", [
    (["space.orifice_diametr_mm=2.0"], "unknown design parameter 'orifice_diametr_mm'"),
    (["dataset.colour=1"], r"unknown key 'colour' in \[dataset\]"),
    (["space.flow_lpm={ lo = 9.0, hi = 3.0 }"], "flow_lpm: lo = 9 is above hi = 3"),
    (["space.orifice_diameter_mm={ lo = -1.0, hi = 3.0 }"],
     "orifice_diameter_mm = -1: orifice_diameter_mm=-1 is outside the valid range"),
    (["space.fluid_temp_c={ lo = -20.0, hi = 80.0 }"], "outside the validity of fluid"),
    (["dataset.n=0"], r"\[dataset\] n = 0: Input should be greater than or equal to 1"),
    (["dataset.workers=-1"], r"\[dataset\] workers = -1: .*greater than or equal to 0"),
    (["nonsense.key=1"], r"unknown section\(s\) 'nonsense'"),
])
def test_config_errors_are_clear_and_early(sets, match, tmp_path):
    with pytest.raises(ConfigError, match=match):
        load_config(None, sets)
    assert not (tmp_path / "artifacts").exists()  # nothing was started


def test_generate_load_round_trip_and_refusal():
    cfg = quick_config()
    m = generate(cfg, progress=False)
    assert m["complete"] and m["rows"] == {"train": 6, "holdout": 2}
    train = load_dataset("default", "train")
    hold = load_dataset("default", "holdout")
    assert len(train) == 6 and len(hold) == 2 and train["status"].eq("ok").all()
    assert set(train["sample_id"]).isdisjoint(hold["sample_id"])
    import pyarrow.parquet as pq
    part = sorted(Path(os.environ["ARTIFACTS_DIR"]).glob("datasets/default/parts/*.parquet"))[0]
    units = json.loads(pq.read_schema(part).metadata[b"units"])
    assert units["orifice_diameter_mm"] == "mm" and units["oaspl_proxy_db"].startswith("dB")
    # the same command again computes nothing
    assert generate(cfg, progress=False)["last_run"]["designs_computed"] == 0
    with pytest.raises(DatasetError, match="different config or seed.*--overwrite"):
        generate(quick_config(extra=["dataset.seed=5"]), progress=False)
    m2 = generate(quick_config(extra=["dataset.seed=5"]), overwrite=True, progress=False)
    assert m2["complete"]


def test_damaged_dataset_is_reported():
    generate(quick_config(), progress=False)
    parts = sorted(Path(os.environ["ARTIFACTS_DIR"]).glob("datasets/default/parts/train-*"))
    parts[0].write_bytes(b"not parquet")
    with pytest.raises(DatasetError, match=f"{parts[0].name} does not match the sha256"):
        load_dataset("default", "train")
    parts[0].unlink()
    with pytest.raises(DatasetError, match=f"{parts[0].name} is listed in .*manifest.json but "
                                           "missing.*re-run the same `poppet dataset`"):
        load_dataset("default", "train")
    generate(quick_config(), progress=False)  # recomputes exactly that chunk
    assert len(load_dataset("default", "train")) == 6


def _cli(args, env):
    return [sys.executable, "-m", "data_gen", *args, *sum((["--set", s] for s in QUICK), [])]


@pytest.mark.slow
def test_sigkill_inside_a_part_write_then_resume_loses_nothing_and_leaves_no_temp(tmp_path):
    """The kill lands inside the 3rd part's write (after the manifest and two parts), placed by
    a hook on the atomic rename, not by timing."""
    env = {**os.environ, "ARTIFACTS_DIR": str(tmp_path / "art")}
    args = ["--n", "12", "--set", "dataset.chunk_size=2", "--name", "killed"]
    hook = [sys.executable, str(Path(__file__).parent / "kill_inside_write.py"), "4",
            "rom.artifacts"]
    proc = subprocess.run([*hook, *_cli(args, env)[1:]], env=env, capture_output=True,
                          timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    parts = tmp_path / "art" / "datasets" / "killed" / "parts"
    assert len(list(parts.glob("*.parquet"))) == 2
    assert len(list(parts.glob(".*.tmp"))) == 1  # the write the kill interrupted
    done = subprocess.run(_cli(args, env), env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    df = pd.concat([load_dataset("killed", s, root=tmp_path / "art" / "datasets")
                    for s in ("train", "holdout")])
    assert len(df) == 15 and df["sample_id"].is_unique
    assert not list((tmp_path / "art").rglob(".*.tmp"))


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_dask_scheduler_and_workers_on_loopback_give_the_same_rows(tmp_path):
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    bindir = Path(sys.executable).parent
    procs = [subprocess.Popen([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(bindir / "dask"), "worker", addr, "--nthreads", "1", "--no-dashboard"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path))
        base = ["dataset.n=6", "dataset.chunk_size=2", "simulation.t_end_s=0.01",
                "simulation.free_run_s=0.02"]
        dask_cfg = load_config(None, [*base, f'dataset.scheduler="{addr}"',
                                      'dataset.name="on_dask"'])
        local_cfg = load_config(None, [*base, "dataset.in_process=true",
                                       'dataset.name="in_process"'])
        generate(dask_cfg, progress=False)
        generate(local_cfg, progress=False)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    for split in ("train", "holdout"):
        a = load_dataset("on_dask", split).drop(columns="eval_seconds")
        b = load_dataset("in_process", split).drop(columns="eval_seconds")
        a = a.sort_values("sample_id").reset_index(drop=True)
        b = b.sort_values("sample_id").reset_index(drop=True)
        pd.testing.assert_frame_equal(a, b)
