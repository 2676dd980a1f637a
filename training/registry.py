"""The model registry, write side: a version folder written under a temporary name and renamed
into place; the champion pointer replaced atomically (write, fsync, rename)."""

from __future__ import annotations

import os
import secrets
import shutil
import sys
import time
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from data_gen.store import DatasetStore
from data_gen.verify import SPLITS
from rom.artifacts import (
    code_version,
    remove_stale_temps,
    sha256_of,
    write_json_atomic,
    writer_lock,
)
from rom.surrogate.model import Surrogate
from rom.surrogate.registry import champion_path, model_dir, read_champion

LOCK_WAIT_S = 120.0  # a second writer of the same registry waits this long, then is refused

PACKAGES = ("numpy", "scipy", "pandas", "scikit-learn", "torch", "pyarrow", "optuna")


def package_versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for p in PACKAGES:
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = "not installed"
    return out


def dataset_hash(name: str, root: Path | None = None) -> str:
    """sha256 over the part files the dataset's manifest lists (names and contents), in name
    order: the data a model was trained on (load_dataset reads exactly those)."""
    import hashlib

    store = DatasetStore(name, root)
    manifest = store.read_manifest()
    h = hashlib.sha256()
    for f in sorted({e["file"] for split in SPLITS for e in store.listed(manifest, split)}):
        h.update(f.encode())
        h.update(sha256_of(store.parts / f).encode())
    return h.hexdigest()[:16]


def new_version_id() -> str:
    return time.strftime("%Y%m%dT%H%M%S", time.gmtime()) + "-" + secrets.token_hex(3)


@contextmanager
def registry_writing(name: str, root: Path | None = None, wait_s: float = LOCK_WAIT_S):
    """One writer per model registry; then what writers that died left is removed: the
    unfinished version folders (versions/.tmp-*) and the temporary files of the champion
    pointer (.champion.json.*.tmp)."""
    base = model_dir(name, root)
    with writer_lock(base / ".registry.lock", f"model registry {name!r}", wait_s):
        for stale in (base / "versions").glob(".tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)
        remove_stale_temps(base)
        yield base


def register(name: str, surrogate: Surrogate, manifest: dict, write_extra=None,
             root: Path | None = None) -> str:
    """Write a new version of model `name`; returns its id. `write_extra(folder)` may add
    reports and plots (not hashed). Nothing is visible under versions/ until complete."""
    with registry_writing(name, root):
        return _register_locked(name, surrogate, manifest, write_extra, root)


def _register_locked(name, surrogate, manifest, write_extra, root) -> str:
    vid = new_version_id()
    base = model_dir(name, root) / "versions"
    base.mkdir(parents=True, exist_ok=True)
    tmp = base / f".tmp-{vid}"
    try:
        files = surrogate.save(tmp)
        if write_extra is not None:
            write_extra(tmp)
        man = {**manifest, "version": vid, "model_name": name, "created": time.time(),
               "code_version": code_version(), "packages": package_versions(),
               "estimator": surrogate.kind, "inputs": surrogate.features.kind,
               "targets": list(surrogate.targets),
               "files": {f: sha256_of(tmp / f) for f in files}}
        write_json_atomic(tmp / "manifest.json", man)
        os.replace(tmp, base / vid)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return vid


def promote(name: str, vid: str, reason: str, root: Path | None = None, **info) -> dict:
    """Make `vid` the champion (atomic replace of champion.json); returns the new pointer."""
    from rom.surrogate.model import RegistryError
    from rom.surrogate.registry import real_version_dir, version_dir

    if real_version_dir(name, vid, root) is None:
        raise RegistryError(f"cannot promote {vid!r}: no folder {version_dir(name, vid, root)}")
    with registry_writing(name, root):
        try:
            previous = read_champion(name, root)
        except RegistryError:  # a damaged pointer is replaced, not followed
            previous = None
        pointer = {"version": vid, "promoted": time.time(), "reason": reason,
                   "previous": previous["version"] if previous else None, **info}
        write_json_atomic(champion_path(name, root), pointer)
    return pointer


__all__ = ["LOCK_WAIT_S", "PACKAGES", "package_versions", "dataset_hash", "new_version_id",
           "registry_writing", "register", "promote"]
