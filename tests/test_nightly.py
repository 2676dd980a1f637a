"""Nightly retraining: gated promotion, the lock, interruption at every step, history."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import TINY

from data_gen import load_dataset
from rom.config import load_config
from rom.surrogate.registry import read_champion
from training.nightly import (
    NightlyConfig,
    NightlyLocked,
    decide,
    read_history,
    round_lock,
    run_round,
)

NIGHTLY = [*TINY, "nightly.n=8", "nightly.pool=40"]


@pytest.fixture
def art(trained, tmp_path, monkeypatch):
    root, summary = trained
    shutil.copytree(root, tmp_path / "art")
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    return tmp_path / "art", summary


def _metrics(r2, band, acc, brier, rmse):
    return {"stability_margin": {"r2": r2, "band_rmse": band},
            "oaspl_proxy_db": {"r2": r2, "rmse": rmse}, "band_200_800_db": {"r2": r2},
            "freq_hz": {"r2": r2}, "stable": {"accuracy": acc, "brier": brier}}


def test_decide_promotes_better_and_refuses_worse():
    nc = NightlyConfig()
    champ = _metrics(0.95, 0.020, 0.97, 0.02, 3.0)
    better = _metrics(0.96, 0.015, 0.98, 0.015, 2.8)
    worse_gate = _metrics(0.96, 0.030, 0.98, 0.015, 2.8)  # band RMSE up by 0.01 > 0.002
    worse_main = _metrics(0.95, 0.020, 0.97, 0.02, 3.1)  # main metric worse, gates within
    within = _metrics(0.949, 0.021, 0.966, 0.021, 2.99)  # small regressions inside tolerance
    assert decide(champ, better, nc)["promote"]
    d = decide(champ, worse_gate, nc)
    assert not d["promote"] and "stability_margin.band_rmse" in d["reason"]
    assert not decide(champ, worse_main, nc)["promote"]
    assert decide(champ, within, nc)["promote"]


def test_round_grows_data_trains_decides_and_history_grows_by_one(art):
    root, summary = art
    cfg = load_config(None, NIGHTLY)
    before = len(load_dataset("default", "train"))
    e1 = run_round(cfg, progress=False)
    assert e1["round"] == 1 and e1["new_rows"] == 8
    assert len(read_history("default")) == 1
    train = load_dataset("default", "train")
    assert len(train) == before + 8 and train["sample_id"].is_unique
    assert len(load_dataset("default", "holdout")) == 20  # the holdout never grows
    champ = read_champion()["version"]
    assert champ == (e1["challenger"] if e1["decision"]["promote"] else summary["version"])
    e2 = run_round(cfg, progress=False)
    assert e2["round"] == 2 and len(read_history("default")) == 2
    assert e2["champion"] == champ
    assert len(load_dataset("default", "train")) == before + 16
    report = (root / "models/default/nightly/report.md").read_text()
    assert "Round 2" in report and (root / "models/default/nightly/rounds.png").exists()


def test_worse_challenger_is_not_promoted_and_better_one_is(art):
    cfg_bad = load_config(None, [*NIGHTLY, "training.epochs=1"])
    champ = read_champion()["version"]
    e = run_round(cfg_bad, progress=False)  # one epoch: worse than the trained champion
    assert not e["decision"]["promote"] and read_champion()["version"] == champ
    # now make that untrained model the champion: a properly trained challenger must beat it
    from training.registry import promote

    promote("default", e["challenger"], "test: a weak champion")
    e2 = run_round(load_config(None, NIGHTLY), progress=False)
    assert e2["decision"]["promote"], e2["decision"]
    assert read_champion()["version"] == e2["challenger"]


def test_a_second_concurrent_round_is_refused(art):
    cfg = load_config(None, NIGHTLY)
    with round_lock("default"):
        with pytest.raises(NightlyLocked, match="nightly retraining of .* another process"):
            run_round(cfg, progress=False)
    assert read_history("default") == []


@pytest.mark.parametrize("step", ["write_part", "train", "decide", "promote"])
def test_crash_at_any_step_leaves_champion_and_rerun_finishes(art, step):
    cfg = load_config(None, NIGHTLY)
    champ = read_champion()["version"]
    with pytest.raises(RuntimeError, match=f"simulated crash before {step}"):
        run_round(cfg, progress=False, _crash_before=step)
    assert read_champion()["version"] == champ  # untouched by the interrupted round
    entry = run_round(cfg, progress=False)
    assert entry["round"] == 1 and len(read_history("default")) == 1
    train = load_dataset("default", "train")
    assert train["sample_id"].is_unique
    assert train["sample_id"].str.startswith("nightly1-").sum() == 8
    expected = entry["challenger"] if entry["decision"]["promote"] else champ
    assert read_champion()["version"] == expected


def test_kill_9_during_a_round_then_rerun(art):
    root, _ = art
    sets = [a for s in [*NIGHTLY, "nightly.n=30", "nightly.pool=200"] for a in ("--set", s)]
    cmd = [sys.executable, "-m", "training", "nightly", *sets]
    env = {**os.environ, "ARTIFACTS_DIR": str(root)}
    cwd = Path(__file__).resolve().parent.parent
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    state = root / "models/default/nightly/round-1/state.json"
    t0 = time.time()
    while not state.exists() and time.time() - t0 < 60:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    champ = read_champion()["version"]
    rc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    assert rc.returncode == 0, rc.stderr[-2000:]
    hist = read_history("default")
    assert [h["round"] for h in hist] == [1]
    train = load_dataset("default", "train")
    assert train["sample_id"].is_unique
    assert train["sample_id"].str.startswith("nightly1-").sum() == 30
    assert json.loads(state.read_text())["step"] == "done"
    assert read_champion()["version"] in (champ, hist[0]["challenger"])
    assert not list(root.rglob(".*.tmp")) and not list(root.rglob(".tmp-*"))  # no leftovers
