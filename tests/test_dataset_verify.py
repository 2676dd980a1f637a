"""Issue #24: a dataset is verified on load. The manifest lists what belongs (each part with its
sha256 and row count); a foreign or unlisted part, a changed one, NaN or inf in ok rows, strings
in a target column, designs outside the recorded [space] are refused naming the part; extra
parts survive --overwrite unless asked, and their writes survive a kill -9."""
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from data_gen import DatasetError, generate, load_dataset
from data_gen.extras import register_extra, write_extra_part
from data_gen.store import DatasetConflict, DatasetStore, table_bytes
from rom.config import load_config

QUICK = ["simulation.t_end_s=0.01", "simulation.free_run_s=0.02", "dataset.in_process=true",
         "dataset.n=6", "dataset.chunk_size=3"]
TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """One tiny dataset (train: 2 chunks of 3, holdout: 2 rows), made once."""
    root = tmp_path_factory.mktemp("made")
    old = os.environ.get("ARTIFACTS_DIR")
    os.environ["ARTIFACTS_DIR"] = str(root)
    try:
        generate(load_config(None, QUICK), progress=False)
    finally:
        os.environ.pop("ARTIFACTS_DIR") if old is None else os.environ.update(ARTIFACTS_DIR=old)
    return root


@pytest.fixture
def art(made):
    """A private copy of the dataset, in this test's ARTIFACTS_DIR."""
    dest = Path(os.environ["ARTIFACTS_DIR"])
    shutil.copytree(made, dest)
    return dest / "datasets" / "default"


def _manifest(folder):
    return json.loads((folder / "manifest.json").read_text())


def _rewrite(folder, file, change, rehash=True):
    """Change a part's rows and (rehash) record its new hash and row count in the manifest,
    as a tamperer with write access would: only the content checks can catch it then."""
    path = folder / "parts" / file
    df = change(pd.read_parquet(path))
    data = table_bytes(df)
    path.write_bytes(data)
    if rehash:
        import hashlib

        man = _manifest(folder)
        for e in man["parts"] + man.get("extra_parts", []):
            if e["file"] == file:
                e["sha256"], e["rows"] = hashlib.sha256(data).hexdigest(), len(df)
        (folder / "manifest.json").write_text(json.dumps(man))
    return df


def test_the_manifest_lists_every_part_with_its_hash_and_rows(art):
    man = _manifest(art)
    assert man["format"] == 2
    assert [(e["file"], e["rows"]) for e in man["parts"]] == [
        ("holdout-00000.parquet", 2), ("train-00000.parquet", 3), ("train-00001.parquet", 3)]
    assert all(len(e["sha256"]) == 64 for e in man["parts"])
    assert len(load_dataset("default", "train")) == 6


def test_a_foreign_chunk_with_more_rows_than_planned_is_refused(art):
    """The issue's train-00099.parquet with margin 9.9 (50 rows where 6 are planned)."""
    df = pd.read_parquet(art / "parts" / "train-00000.parquet")
    foreign = pd.concat([df] * 17, ignore_index=True).iloc[:50]
    foreign["sample_id"] = [f"train-0-{i:06d}" for i in range(100, 150)]
    foreign["stability_margin"] = 9.9
    (art / "parts" / "train-00099.parquet").write_bytes(table_bytes(foreign))
    with pytest.raises(DatasetError, match="train-00099.parquet is not listed in .*manifest.json"):
        load_dataset("default", "train")
    with pytest.raises(DatasetError, match="train-00099.parquet: chunk 99 is not in the plan"):
        generate(load_config(None, QUICK), progress=False)  # the writer does not adopt it


def test_an_unlisted_extra_part_is_refused(art):
    df = pd.read_parquet(art / "parts" / "train-00000.parquet")
    df["sample_id"] = [f"evil-{i}" for i in range(len(df))]
    (art / "parts" / "train-x-evil.parquet").write_bytes(table_bytes(df))
    with pytest.raises(DatasetError, match="train-x-evil.parquet is not listed in .*not part of "
                                           "this dataset"):
        load_dataset("default", "train")
    with pytest.raises(DatasetError, match="train-x-evil.parquet is not listed"):
        load_dataset("default", "holdout")  # the folder is one unit


@pytest.mark.parametrize("column, value, match", [
    ("stability_margin", np.nan, r"row 1 .*stability_margin=nan in an ok row is not finite"),
    ("oaspl_worst_db", np.inf, r"row 1 .*oaspl_worst_db=inf in an ok row is not finite"),
    ("orifice_diameter_mm", 55.0, r"row 1 .*orifice_diameter_mm=55.0 is outside the dataset's "
                                  r"\[space\] range \[1, 3\]"),
    ("orifice_count", 6.0, r"row 1 .*orifice_count=6.0 is outside the dataset's fixed value 4"),
    ("hard_excited", None, r"row 1 .*hard_excited=None in an ok row \(expected True/False\)"),
])
def test_rehashed_parts_with_bad_values_are_refused_naming_part_and_row(art, column, value,
                                                                          match):
    def change(df):
        df[column] = df[column].astype(object) if value is None else df[column]
        df.loc[1, column] = value
        return df

    _rewrite(art, "train-00001.parquet", change)
    with pytest.raises(DatasetError, match=r"train-00001.parquet: " + match):
        load_dataset("default", "train")
    assert len(load_dataset("default", "holdout")) == 2  # the other split is unaffected


def test_strings_in_a_target_column_are_refused(art):
    _rewrite(art, "train-00000.parquet",
             lambda df: df.assign(oaspl_proxy_db=df["oaspl_proxy_db"].astype(str)))
    with pytest.raises(DatasetError, match=r"train-00000.parquet: column 'oaspl_proxy_db' has "
                                           r"dtype .* \(expected numbers\)"):
        load_dataset("default", "train")


def test_a_design_inside_the_space_that_is_not_a_valid_design_is_refused(art):
    man = _manifest(art)
    man["config"]["space"]["seat_diameter_mm"] = {"lo": 4.0, "hi": 9.0, "log": False}
    (art / "manifest.json").write_text(json.dumps(man))
    assert len(load_dataset("default", "train")) == 6

    def invalid(df):
        df.loc[2, ["seat_diameter_mm", "spool_diameter_mm"]] = [8.5, 8.0]
        return df

    _rewrite(art, "train-00000.parquet", invalid)
    with pytest.raises(DatasetError, match=r"train-00000.parquet: row 2 .*not a valid design: "
                                           r"spool_diameter_mm=8 must be larger than "
                                           r"seat_diameter_mm=8.5"):
        load_dataset("default", "train")


def test_a_changed_part_without_a_new_hash_or_with_other_rows_is_refused(art):
    _rewrite(art, "train-00001.parquet", lambda df: df.assign(stability_margin=-df[
        "stability_margin"]), rehash=False)
    with pytest.raises(DatasetError, match="train-00001.parquet does not match the sha256"):
        load_dataset("default", "train")
    _rewrite(art, "train-00001.parquet", lambda df: df.iloc[:2])
    with pytest.raises(DatasetError, match="train-00001.parquet: its sample ids are not the "
                                           "planned chunk's"):
        load_dataset("default", "train")


def test_a_manifest_without_hashes_loads_checked_and_the_writer_records_them(art, caplog):
    """Datasets written before this change: the planned chunks are the files of the plan's
    names, checked for rows, sample ids and content; `poppet dataset` records the hashes."""
    man = _manifest(art)
    for key in ("format", "parts"):
        man.pop(key)
    (art / "manifest.json").write_text(json.dumps(man))
    with caplog.at_level(logging.WARNING, logger="data_gen"):
        assert len(load_dataset("default", "train")) == 6
    assert "written before part hashes" in caplog.text
    _rewrite(art, "train-00001.parquet", lambda df: df.assign(orifice_diameter_mm=55.0),
             rehash=False)
    with pytest.raises(DatasetError, match="train-00001.parquet: row 0 .*orifice_diameter_mm=55"):
        load_dataset("default", "train")
    (art / "parts" / "train-00001.parquet").unlink()
    m = generate(load_config(None, QUICK), progress=False)  # recomputes the chunk, records all
    assert m["format"] == 2 and m["last_run"]["designs_computed"] == 3
    assert len(m["parts"]) == 3 and len(load_dataset("default", "train")) == 6


def _add_extra(tag="search-s1", change=None):
    store = DatasetStore("default")
    rows = load_dataset("default", "train").drop(columns="eval_seconds")
    rows["sample_id"] = [f"search-s1-{i}" for i in range(len(rows))]
    rows = change(rows) if change else rows
    with store.writing():
        path = write_extra_part(store, "train", tag, rows)
        if path is not None:
            register_extra(store, "train", path, "search", study="s1")
    return path


def test_extra_parts_are_listed_with_hashes_and_rows_that_do_not_belong_are_left_out(art,
                                                                                     caplog):
    def half_outside(df):
        df.loc[:2, "flow_lpm"] = 15.0  # outside the recorded [2, 12]
        return df

    with caplog.at_level(logging.WARNING, logger="data_gen"):
        path = _add_extra(change=half_outside)
    assert "3 of 6 new rows for train-x-search-s1.parquet are left out" in caplog.text
    assert "flow_lpm=15.0 is outside" in caplog.text
    entry = _manifest(art)["extra_parts"][0]
    assert entry["rows"] == 3 and entry["source"] == "search" and len(entry["sha256"]) == 64
    assert len(load_dataset("default", "train")) == 9
    assert path.name == entry["file"]


def test_overwrite_says_what_it_deletes_and_keeps_the_extra_parts(art, caplog):
    _add_extra()
    other = load_config(None, [*QUICK, "dataset.seed=5"])
    with caplog.at_level(logging.WARNING, logger="data_gen"):
        m = generate(other, overwrite=True, progress=False)
    assert "deleting manifest.json and 3 part file(s) (8 rows)" in caplog.text
    assert "keeping 1 extra part(s) (6 rows: train-x-search-s1.parquet" in caplog.text
    assert m["overwrite"]["kept_extra_parts"] == ["train-x-search-s1.parquet"]
    assert [e["file"] for e in m["extra_parts"]] == ["train-x-search-s1.parquet"]
    train = load_dataset("default", "train")
    assert len(train) == 12 and train["sample_id"].str.startswith("search-s1-").sum() == 6
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="data_gen"):
        m = generate(load_config(None, QUICK), overwrite=True, drop_extras=True, progress=False)
    assert "1 of them extra parts (6 verified rows: train-x-search-s1.parquet)" in caplog.text
    assert m["extra_parts"] == [] and not (art / "parts" / "train-x-search-s1.parquet").exists()
    assert len(load_dataset("default", "train")) == 6


def test_overwrite_refuses_when_an_extra_part_does_not_fit_the_new_space(art):
    _add_extra()
    narrow = load_config(None, [*QUICK, "space.flow_lpm={ lo = 2.0, hi = 3.0 }"])
    before = sorted(p.name for p in (art / "parts").iterdir())
    with pytest.raises(DatasetConflict, match=r"--overwrite refused: 1 of the 1 extra parts .*"
                                              r"flow_lpm=.* is outside .*--drop-extras.*nothing "
                                              "was deleted"):
        generate(narrow, overwrite=True, progress=False)
    assert sorted(p.name for p in (art / "parts").iterdir()) == before
    assert len(load_dataset("default", "train")) == 12


WRITER = """import sys
from data_gen import load_dataset
from data_gen.extras import register_extra, write_extra_part
from data_gen.store import DatasetStore
rows = load_dataset("default", "train").drop(columns="eval_seconds")
rows["sample_id"] = [f"nightly9-{i}" for i in range(len(rows))]
store = DatasetStore("default")
with store.writing():
    path = write_extra_part(store, "train", "nightly-default-round0009", rows)
    register_extra(store, "train", path, "nightly", round=9)
"""


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_a_kill_inside_an_extra_part_write_loses_nothing_and_the_next_lock_settles_it(
        art, tmp_path, n):
    """kill -9 inside the N-th atomic rename of write_extra_part + register_extra: 1 announces
    the part in the manifest, 2 renames the part into place, 3 lists it, 4 records its source.
    Before the next lock a load reads what is listed; the next lock lists an announced part
    that is in place (3) and forgets one that is not (1, 2); no temporary file is left."""
    (tmp_path / "mod").mkdir()
    (tmp_path / "mod" / "extra_writer.py").write_text(WRITER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path / "mod"),
                                                         str(TESTS.parent)])}
    proc = subprocess.run([sys.executable, str(TESTS / "kill_inside_write.py"), str(n),
                           "rom.artifacts", "-m", "extra_writer"], env=env,
                          capture_output=True, timeout=300, cwd=TESTS.parent)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    assert len(load_dataset("default", "train")) == (12 if n == 4 else 6)
    with DatasetStore("default").writing():  # whoever takes the lock next settles it
        pass
    assert not list(art.parent.parent.rglob(".*.tmp"))
    man = _manifest(art)
    assert not man.get("pending_parts")
    listed = n >= 3
    assert [e["file"] for e in man["extra_parts"]] == (
        ["train-x-nightly-default-round0009.parquet"] if listed else [])
    assert (art / "parts" / "train-x-nightly-default-round0009.parquet").exists() == listed
    assert len(load_dataset("default", "train")) == (12 if listed else 6)
