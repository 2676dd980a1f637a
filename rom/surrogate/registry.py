"""The model registry, read side: $ARTIFACTS_DIR/models/<name>/versions/<id>/ and the champion
pointer models/<name>/champion.json ({"version": "<id>", ...}). Writing lives in `training`.

Model names and version ids are checked by `rom.artifacts.safe_name`, so no pointer or argument
can reach a folder outside the registry."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rom.artifacts import artifacts_dir, artifacts_origin, safe_name
from rom.errors import RegistryError
from rom.surrogate.model import STUDENT_DIR, Surrogate, read_json


def model_dir(name: str = "default", root: Path | None = None) -> Path:
    """The registry folder of model `name`: <root>/models/<name>.

    Parameters
    ----------
    name : str
        The model name (checked by `rom.artifacts.safe_name`).
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.

    Returns
    -------
    pathlib.Path
        The folder (which need not exist).

    Raises
    ------
    InvalidNameError
        `name` is not a safe name.

    Examples
    --------
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import model_dir
    >>> model_dir("default", Path("/data")).as_posix()
    '/data/models/default'
    """
    return Path(root or artifacts_dir()) / "models" / safe_name(name, "model name")


def version_dir(name: str, version: str, root: Path | None = None) -> Path:
    """The folder of one version of model `name`: <root>/models/<name>/versions/<version>.

    Parameters
    ----------
    name : str
        The model name.
    version : str
        The version id.
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.

    Returns
    -------
    pathlib.Path
        The folder (which need not exist).

    Raises
    ------
    InvalidNameError
        `name` or `version` is not a safe name.

    Examples
    --------
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import version_dir
    >>> version_dir("default", "v1", Path("/data")).as_posix()
    '/data/models/default/versions/v1'
    """
    return model_dir(name, root) / "versions" / safe_name(version, "model version")


def real_version_dir(name: str, version: str, root: Path | None = None) -> Path | None:
    """The version's folder if it is a real folder inside the registry (not a symlink, not
    resolving anywhere else); None when there is none; a RegistryError when it is a link.

    Parameters
    ----------
    name : str
        The model name.
    version : str
        The version id.
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.

    Returns
    -------
    pathlib.Path or None
        The version folder, or None when it does not exist.

    Raises
    ------
    RegistryError
        The folder is a symbolic link, or resolves outside the model's versions folder.
    InvalidNameError
        `name` or `version` is not a safe name.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import real_version_dir
    >>> with tempfile.TemporaryDirectory() as d:
    ...     print(real_version_dir("default", "v1", Path(d)))
    None
    """
    folder = version_dir(name, version, root)
    if folder.is_symlink() or (folder.exists() and folder.resolve().parent
                               != folder.parent.resolve()):
        raise RegistryError(f"{folder} is a symbolic link (to {folder.resolve()}), not a "
                            "version folder of the registry: refused (a version is a real "
                            f"folder under {folder.parent}; copy it there instead)")
    return folder if folder.is_dir() else None


def champion_path(name: str = "default", root: Path | None = None) -> Path:
    """The champion pointer file of model `name`: <root>/models/<name>/champion.json.

    Parameters
    ----------
    name : str
        The model name.
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.

    Returns
    -------
    pathlib.Path
        The pointer's path (which need not exist).

    Raises
    ------
    InvalidNameError
        `name` is not a safe name.

    Examples
    --------
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import champion_path
    >>> champion_path("default", Path("/data")).name
    'champion.json'
    """
    return model_dir(name, root) / "champion.json"


def read_champion(name: str = "default", root: Path | None = None) -> dict[str, Any] | None:
    """The champion pointer, or None when no model has been promoted. The pointer must name
    an existing version folder of this model.

    Parameters
    ----------
    name : str
        The model name.
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.

    Returns
    -------
    dict or None
        The pointer ({"version": "<id>", ...}), or None when champion.json does not exist.

    Raises
    ------
    RegistryError
        The pointer is not valid JSON, its version is not a string or a safe name, or it
        names a version with no real folder.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import read_champion
    >>> with tempfile.TemporaryDirectory() as d:
    ...     print(read_champion("default", Path(d)))
    None
    """
    path = champion_path(name, root)
    if not path.exists():
        return None
    pointer = read_json(path)
    version = pointer.get("version")
    if not isinstance(version, str):
        raise RegistryError(f"{path}: 'version' must be a version id string, got {version!r}")
    try:
        folder = version_dir(name, version, root)
        real = real_version_dir(name, version, root)
    except (ValueError, RegistryError) as exc:
        raise RegistryError(f"{path}: {exc}") from None
    if real is None:
        raise RegistryError(f"{path} names version {version!r}, which has no folder at "
                            f"{folder}; known versions: {list_versions(name, root) or 'none'}")
    return pointer


def list_versions(name: str = "default", root: Path | None = None) -> list[str]:
    """The version ids of model `name`: its real version folders, sorted.

    Symbolic links and hidden folders (a version being written) are left out.

    Parameters
    ----------
    name : str
        The model name.
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.

    Returns
    -------
    list of str
        The version ids; empty when the model has none.

    Raises
    ------
    InvalidNameError
        `name` is not a safe name.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import list_versions, model_dir
    >>> with tempfile.TemporaryDirectory() as d:
    ...     for v in ("v2", "v1", ".v3"):
    ...         (model_dir("default", Path(d)) / "versions" / v).mkdir(parents=True)
    ...     list_versions("default", Path(d))
    ['v1', 'v2']
    """
    base = model_dir(name, root) / "versions"
    if not base.exists():
        return []
    return sorted(p.name for p in base.iterdir() if p.is_dir() and not p.is_symlink()
                  and not p.name.startswith("."))


def load_version(name: str, version: str, root: Path | None = None,
                 device: str = "auto") -> tuple[Surrogate, dict[str, Any]]:
    """The surrogate of one version and its manifest, every file checked against the manifest;
    the folder and its files must be real ones inside the registry (no symbolic links).

    Parameters
    ----------
    name : str
        The model name.
    version : str
        The version id.
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.
    device : str
        Where a torch estimator runs: "auto" (CUDA when available, else CPU), "cpu", "cuda".

    Returns
    -------
    tuple of (Surrogate, dict)
        The loaded surrogate and the version's manifest.json.

    Raises
    ------
    RegistryError
        No such version; a manifest that is missing, invalid, of another version or lists no
        files; a file that is a link, outside the version, missing, or whose sha256 differs;
        a stored model of absurd size.
    InvalidNameError
        `name`, `version` or a listed file name is not a safe name.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import load_version
    >>> with tempfile.TemporaryDirectory() as d:
    ...     load_version("default", "v1", Path(d))
    Traceback (most recent call last):
    ...
    rom.errors.RegistryError: no version 'v1' of model 'default' under ...; known versions: none
    >>> sur, manifest = load_version("default", "20250101-000000")  # doctest: +SKIP
    """
    folder = version_dir(name, version, root)
    if real_version_dir(name, version, root) is None:
        known = list_versions(name, root)
        raise RegistryError(f"no version {version!r} of model {name!r} under {folder.parent}; "
                            f"known versions: {known or 'none'}")
    manifest = read_json(folder / "manifest.json")
    if manifest.get("version") != version:
        raise RegistryError(f"{folder / 'manifest.json'} describes version "
                            f"{manifest.get('version')!r}, not {version!r}")
    files = manifest.get("files")
    if not isinstance(files, dict) or not files or not all(
            isinstance(v, str) for v in files.values()):
        raise RegistryError(f"{folder / 'manifest.json'} lists no files with their sha256")
    for f in files:
        # a file of the version, or of its screening student's one subfolder
        head, _, tail = f.rpartition("/")
        if head not in ("", STUDENT_DIR):
            raise RegistryError(f"file name {f!r} in {folder / 'manifest.json'} is not a file "
                                f"of the version (only '{STUDENT_DIR}/' may prefix one)")
        safe_name(tail, f"file name in {folder / 'manifest.json'}")
        if (folder / f).is_symlink() or (head and (folder / head).is_symlink()):
            raise RegistryError(f"{folder / f} is a symbolic link: refused (the files of a "
                                "version are its own)")
    return Surrogate.load(folder, files, device=device), manifest


def load_champion(name: str = "default", root: Path | None = None,
                  device: str = "auto") -> tuple[Surrogate, dict[str, Any]]:
    """The surrogate of the champion version of model `name` and its manifest (`load_version`).

    Parameters
    ----------
    name : str
        The model name.
    root : pathlib.Path, optional
        The artifacts folder; None uses `rom.artifacts.artifacts_dir`.
    device : str
        Where a torch estimator runs: "auto", "cpu" or "cuda".

    Returns
    -------
    tuple of (Surrogate, dict)
        The loaded surrogate and its version's manifest.json.

    Raises
    ------
    RegistryError
        The model has no champion (never promoted, or another ARTIFACTS_DIR), or what
        `read_champion` and `load_version` refuse.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.surrogate.registry import load_champion
    >>> with tempfile.TemporaryDirectory() as d:
    ...     load_champion("default", Path(d))
    Traceback (most recent call last):
    ...
    rom.errors.RegistryError: model 'default' has no champion: ...
    >>> from rom import Design
    >>> sur, manifest = load_champion()  # doctest: +SKIP
    >>> sur.predict([Design(flow_lpm=7.0)])  # doctest: +SKIP
    """
    pointer = read_champion(name, root)
    if pointer is None:
        where = f"root {root}" if root else artifacts_origin()
        raise RegistryError(f"model {name!r} has no champion: looked for "
                            f"{champion_path(name, root)} ({where}); run `poppet train` "
                            "(`make train`) first, or point ARTIFACTS_DIR at the folder that "
                            "holds models/")
    return load_version(name, pointer["version"], root, device)


__all__ = ["model_dir", "version_dir", "real_version_dir", "champion_path", "read_champion",
           "list_versions", "load_version", "load_champion"]
