"""Where the pipeline writes and how: $ARTIFACTS_DIR (default ./artifacts), safe names,
JSON read/write (atomic), file hashes, and the one-writer locks."""

from __future__ import annotations

import hashlib
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from rom.errors import InvalidNameError, LockedError, WorkbenchError

# A name becomes one path component: letters, digits, '.', '_', '-'; no leading dot or dash.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}")


def artifacts_dir() -> Path:
    """$ARTIFACTS_DIR, or ./artifacts of the current folder, as an absolute path (a path that
    is a file, not a folder, is a WorkbenchError).

    The folder is not created here; the writers create it when missing.

    Returns
    -------
    pathlib.Path
        The resolved artifacts folder.

    Raises
    ------
    WorkbenchError
        The path exists and is a file, not a folder.

    Examples
    --------
    >>> from rom.artifacts import artifacts_dir
    >>> artifacts_dir().is_absolute()
    True
    """
    path = Path(os.environ.get("ARTIFACTS_DIR", "artifacts")).resolve()
    if path.exists() and not path.is_dir():
        raise WorkbenchError(f"ARTIFACTS_DIR={str(path)!r} is a file, not a folder: point it "
                             "at a folder (it is created when missing)")
    return path


def artifacts_origin() -> str:
    """How artifacts_dir() was chosen, for "not found" messages.

    Returns
    -------
    str
        ``ARTIFACTS_DIR=... -> <folder>`` when the variable is set, else a sentence saying
        ./artifacts of the current folder is used and how to choose another.

    Raises
    ------
    WorkbenchError
        As `artifacts_dir`: the path is a file.

    Examples
    --------
    >>> from rom.artifacts import artifacts_origin
    >>> "ARTIFACTS_DIR" in artifacts_origin()
    True
    """
    env = os.environ.get("ARTIFACTS_DIR")
    if env:
        return f"ARTIFACTS_DIR={env!r} -> {artifacts_dir()}"
    return (f"ARTIFACTS_DIR is not set, so ./artifacts of the current folder: {artifacts_dir()}"
            "; set ARTIFACTS_DIR to use another folder")


def safe_name(value: Any, what: str) -> str:
    """`value` if it is a safe single path component (`what` names it in the error).

    Parameters
    ----------
    value : str
        The name: 1-128 letters, digits, '.', '_' or '-', starting with a letter or digit,
        without '..' (`NAME_PATTERN`).
    what : str
        What the name is ("dataset", "model", ...), for the error message.

    Returns
    -------
    str
        `value` unchanged.

    Raises
    ------
    InvalidNameError
        `value` is not a string or not a safe name.

    Examples
    --------
    >>> from rom.artifacts import safe_name
    >>> safe_name("poppet-v1.2", "model")
    'poppet-v1.2'
    >>> safe_name("../x", "model")
    Traceback (most recent call last):
    ...
    rom.errors.InvalidNameError: model '../x' is not a valid name: ...
    """
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value) or ".." in value:
        raise InvalidNameError(
            f"{what} {value!r} is not a valid name: use 1-128 letters, digits, '.', '_' or '-', "
            "starting with a letter or digit, without '..' (names become folder and file names "
            "under ARTIFACTS_DIR; move the whole tree with ARTIFACTS_DIR instead)")
    return value


def package_version() -> str:
    """The installed poppet-workbench version ("0+unknown" in a tree never installed).

    Returns
    -------
    str
        The distribution's version string.

    Examples
    --------
    >>> from rom.artifacts import package_version
    >>> isinstance(package_version(), str)
    True
    """
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("poppet-workbench")
    except PackageNotFoundError:
        return "0+unknown"


def code_version() -> dict[str, str | bool]:
    """Provenance of what produced an artifact: git revision (and whether rom/ or data_gen/
    had local changes), package version, Python.

    Returns
    -------
    dict
        ``git`` (the HEAD revision, "unknown" outside a checkout), ``dirty`` (bool: local
        changes under rom/ or data_gen/), ``package`` (the installed version, "unknown" when not
        installed) and ``python`` (e.g. "3.12.1").

    Examples
    --------
    >>> from rom.artifacts import code_version
    >>> sorted(code_version())
    ['dirty', 'git', 'package', 'python']
    """
    root = Path(__file__).resolve().parent.parent  # the checkout, when there is one
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "rom", "data_gen"],
                               cwd=root, capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        rev, dirty = "", ""
    from importlib.metadata import PackageNotFoundError, version

    try:
        pkg = version("poppet-workbench")
    except PackageNotFoundError:
        pkg = "unknown"
    return {"git": rev or "unknown", "dirty": bool(dirty.strip()), "package": pkg,
            "python": sys.version.split()[0]}


def sha256_of(path: Path) -> str:
    """The SHA-256 of a file's bytes, read in 1 MiB blocks.

    Parameters
    ----------
    path : pathlib.Path or str
        The file.

    Returns
    -------
    str
        The hex digest (64 characters).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.artifacts import sha256_of
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "empty.bin"
    ...     _ = p.write_bytes(b"")
    ...     sha256_of(p)[:16]
    'e3b0c44298fc1c14'
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_json(path: Path, error: type[WorkbenchError] = WorkbenchError,
              kind: type = dict) -> Any:
    """The JSON document at `path`, which must be a `kind` (dict by default); any failure is
    an `error` naming the file.

    Parameters
    ----------
    path : pathlib.Path or str
        The JSON file.
    error : type of WorkbenchError
        The error class raised on any failure.
    kind : type
        The type the top-level value must have (``dict``: a JSON object; ``list``: an array).

    Returns
    -------
    object
        The parsed document, an instance of `kind`.

    Raises
    ------
    WorkbenchError
        (`error`) The file is missing, unreadable, not valid JSON, or not a `kind`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.artifacts import read_json, write_json_atomic
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_json_atomic(Path(d) / "a.json", {"n": 3})
    ...     read_json(Path(d) / "a.json")
    {'n': 3}
    """
    path = Path(path)
    try:
        obj = json.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{path} is missing") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{path} is not valid JSON ({exc})") from None
    except OSError as exc:
        raise error(f"{path} cannot be read ({exc.strerror or exc})") from None
    if not isinstance(obj, kind):
        raise error(f"{path} holds a JSON {type(obj).__name__}, expected an object "
                    f"({kind.__name__})")
    return obj


def read_toml(path: Path, error: type[WorkbenchError] = WorkbenchError,
              what: str = "file") -> dict[str, Any]:
    r"""The TOML document at `path`; any failure is an `error` naming `what` and the file.

    Parameters
    ----------
    path : pathlib.Path or str
        The TOML file; at most ``MAX_TOML_BYTES`` are read (`bounded_toml`).
    error : type of WorkbenchError
        The error class raised on any failure.
    what : str
        What the file is ("config", "spec", ...), for the message.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    WorkbenchError
        (`error`) The file is missing, a folder, unreadable, too large, too deeply nested, or
        not valid TOML.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.artifacts import read_toml
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / "a.toml").write_text("[run]\nseed = 1\n")
    ...     read_toml(Path(d) / "a.toml")
    {'run': {'seed': 1}}
    """
    from rom.config.toml_text import MAX_TOML_BYTES, bounded_toml

    path = Path(path)
    try:
        with open(path, "rb") as fh:  # no more than the bound: a huge file is refused fast
            data = fh.read(MAX_TOML_BYTES + 1)
    except FileNotFoundError:
        raise error(f"{what} {path.resolve()} does not exist") from None
    except IsADirectoryError:
        raise error(f"{what} {path} is a folder, not a file") from None
    except OSError as exc:
        raise error(f"{what} {path} cannot be read ({exc.strerror or exc})") from None
    return bounded_toml(data, f"{what} {path}", error)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write to a temporary file beside `path`, fsync, rename into place.

    A reader sees the old file or the whole new one, never part; the temporary file is removed
    when the write fails. The parent folder is created when missing.

    Parameters
    ----------
    path : pathlib.Path or str
        The file to (re)place.
    data : bytes
        Its new content.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.artifacts import atomic_write_bytes
    >>> with tempfile.TemporaryDirectory() as d:
    ...     atomic_write_bytes(Path(d) / "sub" / "x.bin", b"abc")
    ...     (Path(d) / "sub" / "x.bin").read_bytes()
    b'abc'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _json_default(o: Any) -> Any:
    if hasattr(o, "item"):
        return o.item()
    if isinstance(o, (set, tuple)):
        return list(o)
    return str(o)


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write `obj` as indented JSON to `path` atomically (`atomic_write_bytes`).

    numpy scalars become their Python value, sets and tuples lists, and anything else JSON
    cannot hold its ``str()``.

    Parameters
    ----------
    path : pathlib.Path or str
        The JSON file to (re)place.
    obj : object
        The document.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from rom.artifacts import write_json_atomic
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_json_atomic(Path(d) / "a.json", {"x": np.float64(0.5), "s": (1, 2)})
    ...     (Path(d) / "a.json").read_text().split()
    ['{', '"x":', '0.5,', '"s":', '[', '1,', '2', ']', '}']
    """
    atomic_write_bytes(Path(path), (json.dumps(obj, indent=2, default=_json_default)
                                    + "\n").encode())


def remove_stale_temps(folder: Path, pattern: str = ".*.tmp") -> list[Path]:
    """Delete temporary files left by a writer that died; call only while holding the lock.

    Parameters
    ----------
    folder : pathlib.Path or str
        The folder searched (not recursively); a missing folder removes nothing.
    pattern : str
        Glob of the temporary files (those `atomic_write_bytes` makes by default).

    Returns
    -------
    list of pathlib.Path
        The files removed.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.artifacts import remove_stale_temps
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / ".a.json.123.tmp").write_text("")
    ...     [p.name for p in remove_stale_temps(Path(d))]
    ['.a.json.123.tmp']
    """
    folder = Path(folder)
    gone = []
    if folder.is_dir():
        for p in folder.glob(pattern):
            if p.is_file():
                p.unlink(missing_ok=True)
                gone.append(p)
    return gone


@contextmanager
def writer_lock(path: Path, what: str, wait_s: float = 0.0,
                error: type[LockedError] = LockedError) -> Iterator[None]:
    """Hold an exclusive lock on `path` (released by the OS when the process dies).

    wait_s = 0: refuse at once if another process holds it; otherwise wait up to wait_s.
    The refusal (`LockedError`) names the holder (pid, host, command, since when).

    Parameters
    ----------
    path : pathlib.Path or str
        The lock file (created, with its folder, when missing); the holder writes its name
        into it.
    what : str
        What is being written ("dataset 'x'", ...), for the refusal.
    wait_s : float
        Seconds to wait for another holder to let go; 0 refuses at once.
    error : type of LockedError
        The error class of the refusal.

    Returns
    -------
    contextlib.AbstractContextManager
        A context manager holding the lock for the ``with`` block.

    Raises
    ------
    LockedError
        (`error`) Another process holds the lock after `wait_s`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rom.artifacts import writer_lock
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with writer_lock(Path(d) / ".lock", "dataset 'demo'"):
    ...         (Path(d) / ".lock").read_text().startswith("pid ")
    True
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fh = open(path, "a+")
    try:
        _acquire(fh, path, what, wait_s, error)
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()}, since "
                 f"{time.strftime('%Y-%m-%d %H:%M:%S')}: {' '.join(sys.argv)[:200]}\n")
        fh.flush()
        yield
    finally:
        _release(fh)
        fh.close()


try:
    import fcntl

    def _try_lock(fh: IO[str]) -> bool:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False

    def _release(fh: IO[str]) -> None:
        try:
            fcntl.flock(fh, fcntl.LOCK_UN)
        except (OSError, ValueError):
            pass
except ImportError:  # Windows: the filelock package does the same there
    _filelocks: dict[int, Any] = {}

    def _try_lock(fh: IO[str]) -> bool:
        from filelock import FileLock, Timeout

        lock = FileLock(fh.name + ".os")
        try:
            lock.acquire(timeout=0)
        except Timeout:
            return False
        _filelocks[id(fh)] = lock
        return True

    def _release(fh: IO[str]) -> None:
        lock = _filelocks.pop(id(fh), None)
        if lock is not None:
            lock.release()


def _acquire(fh: IO[str], path: Path, what: str, wait_s: float, error: type[LockedError]) -> None:
    deadline = time.monotonic() + max(wait_s, 0.0)
    while not _try_lock(fh):
        if time.monotonic() >= deadline:
            fh.seek(0)
            holder = fh.read().strip() or "a process that has not written its name yet"
            waited = f" after waiting {wait_s:g} s" if wait_s > 0 else ""
            raise error(f"{what} is being written by another process ({holder}; lock "
                              f"{path}); refused{waited}. Wait for it to finish, or use "
                              "another name.")
        time.sleep(0.05)


__all__ = ["NAME_PATTERN", "artifacts_dir", "artifacts_origin", "safe_name", "package_version",
           "code_version", "sha256_of", "read_json", "read_toml", "atomic_write_bytes",
           "write_json_atomic", "remove_stale_temps", "writer_lock"]
