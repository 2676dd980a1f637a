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
    """The versions of Python and of the packages a model depends on (``PACKAGES``).

    Returns
    -------
    dict of str to str
        "python" and each package -> its version, or "not installed".

    Examples
    --------
    >>> from training.registry import PACKAGES, package_versions
    >>> sorted(package_versions()) == sorted(["python", *PACKAGES])
    True
    """
    out = {"python": sys.version.split()[0]}
    for p in PACKAGES:
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = "not installed"
    return out


def dataset_hash(name: str, root: Path | None = None) -> str:
    """sha256 over the part files the dataset's manifest lists (names and contents), in name
    order: the data a model was trained on (load_dataset reads exactly those).

    Parameters
    ----------
    name : str
        The dataset's name.
    root : path-like, optional
        The folder that holds the datasets; None is ``$ARTIFACTS_DIR/datasets``.

    Returns
    -------
    str
        16 hex digits.

    Raises
    ------
    DatasetError
        No manifest, or one that ``DatasetStore.listed`` refuses.

    Examples
    --------
    >>> import tempfile
    >>> from data_gen.store import DatasetError
    >>> from training.registry import dataset_hash
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     try:
    ...         dataset_hash("demo", root=tmp)
    ...     except DatasetError as exc:
    ...         print(str(exc)[:17])
    no dataset 'demo'
    """
    import hashlib

    store = DatasetStore(name, root)
    manifest = store.read_manifest()
    h = hashlib.sha256()
    for f in sorted({e["file"] for split in SPLITS for e in store.listed(manifest, split)}):
        h.update(f.encode())
        h.update(sha256_of(store.parts / f).encode())
    return h.hexdigest()[:16]


def new_version_id() -> str:
    """A new model version id: the UTC time and 6 random hex digits.

    Returns
    -------
    str
        ``"YYYYmmddTHHMMSS-xxxxxx"``.

    Examples
    --------
    >>> import re
    >>> from training.registry import new_version_id
    >>> bool(re.fullmatch(r"[0-9]{8}T[0-9]{6}-[0-9a-f]{6}", new_version_id()))
    True
    """
    return time.strftime("%Y%m%dT%H%M%S", time.gmtime()) + "-" + secrets.token_hex(3)


@contextmanager
def registry_writing(name: str, root: Path | None = None, wait_s: float = LOCK_WAIT_S):
    """One writer per model registry; then what writers that died left is removed: the
    unfinished version folders (versions/.tmp-*) and the temporary files of the champion
    pointer (.champion.json.*.tmp).

    Parameters
    ----------
    name : str
        The model's registry name.
    root : path-like, optional
        The folder that holds ``models/``; None is ``$ARTIFACTS_DIR``.
    wait_s : float
        How long to wait for another writer [s] before refusing.

    Returns
    -------
    contextmanager of pathlib.Path
        The model's folder, while the lock is held.

    Raises
    ------
    LockedError
        Another writer still holds the lock after `wait_s`.

    Examples
    --------
    >>> import tempfile
    >>> from training.registry import registry_writing
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     with registry_writing("demo", root=tmp) as base:
    ...         base.parts[-2:]
    ('models', 'demo')
    """
    base = model_dir(name, root)
    with writer_lock(base / ".registry.lock", f"model registry {name!r}", wait_s):
        for stale in (base / "versions").glob(".tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)
        remove_stale_temps(base)
        yield base


def register(name: str, surrogate: Surrogate, manifest: dict, write_extra=None,
             root: Path | None = None) -> str:
    """Write a new version of model `name`; returns its id. `write_extra(folder)` may add
    reports and plots (not hashed). Nothing is visible under versions/ until complete.

    Parameters
    ----------
    name : str
        The model's registry name.
    surrogate : Surrogate
        The fitted surrogate (its files are saved and hashed).
    manifest : dict
        What the version records (dataset, config, seeds, variant, ...); the version id,
        time, code and package versions, estimator, inputs, targets and file hashes are
        added.
    write_extra : callable, optional
        ``write_extra(folder)`` writes further files into the version's folder.
    root : path-like, optional
        The folder that holds ``models/``; None is ``$ARTIFACTS_DIR``.

    Returns
    -------
    str
        The new version's id (``new_version_id``).

    Raises
    ------
    LockedError
        Another writer holds the registry.

    Examples
    --------
    >>> from training.registry import register
    >>> vid = register("default", surrogate, {"variant": "ensemble:released"})  # doctest: +SKIP
    """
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
    """Make `vid` the champion (atomic replace of champion.json); returns the new pointer.

    Parameters
    ----------
    name : str
        The model's registry name.
    vid : str
        The version to promote; it must be registered.
    reason : str
        Why, recorded in the pointer.
    root : path-like, optional
        The folder that holds ``models/``; None is ``$ARTIFACTS_DIR``.
    **info
        Further fields of the pointer (JSON values, e.g. ``round=3``).

    Returns
    -------
    dict
        The pointer: version, promoted (UNIX time), reason, previous (the former champion's
        version or None), and `info`.

    Raises
    ------
    RegistryError
        No such version.
    LockedError
        Another writer holds the registry.

    Examples
    --------
    >>> import tempfile
    >>> from rom.errors import RegistryError
    >>> from training.registry import promote
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     try:
    ...         promote("demo", "20260101T000000-abcdef", "test", root=tmp)
    ...     except RegistryError as exc:
    ...         print(str(exc)[:39])
    cannot promote '20260101T000000-abcdef'
    """
    from rom.errors import RegistryError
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
