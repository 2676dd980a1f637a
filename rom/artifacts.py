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
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rom.errors import InvalidNameError, LockedError, WorkbenchError

# A name becomes one path component: letters, digits, '.', '_', '-'; no leading dot or dash.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}")


def artifacts_dir() -> Path:
    """$ARTIFACTS_DIR, or ./artifacts of the current folder, as an absolute path (a path that
    is a file, not a folder, is a WorkbenchError)."""
    path = Path(os.environ.get("ARTIFACTS_DIR", "artifacts")).resolve()
    if path.exists() and not path.is_dir():
        raise WorkbenchError(f"ARTIFACTS_DIR={str(path)!r} is a file, not a folder: point it "
                             "at a folder (it is created when missing)")
    return path


def artifacts_origin() -> str:
    """How artifacts_dir() was chosen, for "not found" messages."""
    env = os.environ.get("ARTIFACTS_DIR")
    if env:
        return f"ARTIFACTS_DIR={env!r} -> {artifacts_dir()}"
    return (f"ARTIFACTS_DIR is not set, so ./artifacts of the current folder: {artifacts_dir()}"
            "; set ARTIFACTS_DIR to use another folder")


def safe_name(value: Any, what: str) -> str:
    """`value` if it is a safe single path component (`what` names it in the error)."""
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value) or ".." in value:
        raise InvalidNameError(
            f"{what} {value!r} is not a valid name: use 1-128 letters, digits, '.', '_' or '-', "
            "starting with a letter or digit, without '..' (names become folder and file names "
            "under ARTIFACTS_DIR; move the whole tree with ARTIFACTS_DIR instead)")
    return value


def package_version() -> str:
    """The installed poppet-workbench version ("0+unknown" in a tree never installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("poppet-workbench")
    except PackageNotFoundError:
        return "0+unknown"


def code_version() -> dict[str, str]:
    """Provenance of what produced an artifact: git revision (and whether rom/ or data_gen/
    had local changes), package version, Python."""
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
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_json(path: Path, error: type[WorkbenchError] = WorkbenchError,
              kind: type = dict) -> Any:
    """The JSON document at `path`, which must be a `kind` (dict by default); any failure is
    an `error` naming the file."""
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
              what: str = "file") -> dict:
    """The TOML document at `path`; any failure is an `error` naming `what` and the file."""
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
    """Write to a temporary file beside `path`, fsync, rename into place."""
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


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if isinstance(o, (set, tuple)):
        return list(o)
    return str(o)


def write_json_atomic(path: Path, obj: Any) -> None:
    atomic_write_bytes(Path(path), (json.dumps(obj, indent=2, default=_json_default)
                                    + "\n").encode())


def remove_stale_temps(folder: Path, pattern: str = ".*.tmp") -> list[Path]:
    """Delete temporary files left by a writer that died; call only while holding the lock."""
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
                error: type[LockedError] = LockedError):
    """Hold an exclusive lock on `path` (released by the OS when the process dies).

    wait_s = 0: refuse at once if another process holds it; otherwise wait up to wait_s.
    The refusal (`LockedError`) names the holder (pid, host, command, since when)."""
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

    def _try_lock(fh) -> bool:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False

    def _release(fh) -> None:
        try:
            fcntl.flock(fh, fcntl.LOCK_UN)
        except (OSError, ValueError):
            pass
except ImportError:  # Windows: the filelock package does the same there
    _filelocks: dict[int, Any] = {}

    def _try_lock(fh) -> bool:
        from filelock import FileLock, Timeout

        lock = FileLock(fh.name + ".os")
        try:
            lock.acquire(timeout=0)
        except Timeout:
            return False
        _filelocks[id(fh)] = lock
        return True

    def _release(fh) -> None:
        lock = _filelocks.pop(id(fh), None)
        if lock is not None:
            lock.release()


def _acquire(fh, path: Path, what: str, wait_s: float, error: type[LockedError]) -> None:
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
