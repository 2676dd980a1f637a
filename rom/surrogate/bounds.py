"""The sizes a stored model may have: a version folder whose model.json or gp.npz
describes an absurd architecture (hidden [200000, 200000]: minutes and tens of GB of
allocation) is refused with a RegistryError before anything is allocated. The [training] schema
(training.config) takes its limits from here; the ensemble's layer shapes must also be those of its
weights file, whose size the manifest's sha256 bounds."""

from __future__ import annotations

import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rom.errors import RegistryError

MAX_MEMBERS, MAX_WIDTH, MAX_LAYERS, MAX_FEATURES, MAX_TARGETS = 64, 4096, 16, 4096, 1024
MAX_GP_POINTS = 20_000  # [training] gp_max_points: the GP refactorizes n x n on load


def _whole(where: str, key: str, value: object, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= hi:
        raise RegistryError(f"{where}: {key}={value!r} must be a whole number in [1, {hi}]; "
                            "refused before allocating the model")
    return value


def check_architecture(hyper: Mapping[str, Any], state: Mapping[str, Any]) -> None:
    """A RegistryError unless every size of `hyper` (the ensemble's hyperparameters in
    model.json) is a whole number in its range and the layer shapes they imply are those of
    `state` (the tensors of weights.pt).

    Parameters
    ----------
    hyper : dict
        The hyperparameters: ``n_members`` (1 to MAX_MEMBERS), ``hidden`` (1 to MAX_LAYERS
        widths, each 1 to MAX_WIDTH), ``n_features_in`` (1 to MAX_FEATURES) and ``n_targets``
        (1 to MAX_TARGETS).
    state : dict
        The tensors by name (``layers.<i>.weight``, ``head.weight``), read before the model is
        allocated; only their ``shape`` is looked at.

    Raises
    ------
    RegistryError
        A size outside its range, or a tensor missing or of another shape.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.bounds import check_architecture
    >>> hyper = {"n_members": 2, "hidden": [8], "n_features_in": 3, "n_targets": 1}
    >>> state = {"layers.0.weight": np.zeros((2, 3, 8)), "head.weight": np.zeros((2, 8, 3))}
    >>> check_architecture(hyper, state)
    >>> check_architecture({**hyper, "hidden": [200000]}, state)
    Traceback (most recent call last):
    ...
    rom.errors.RegistryError: model.json: hidden[0]=200000 must be a whole number in [1, 4096]; ...
    """
    where = "model.json"
    if not isinstance(hyper, dict):
        raise RegistryError(f"{where}: the hyperparameters must be an object, got "
                            f"{type(hyper).__name__}")
    members = _whole(where, "n_members", hyper.get("n_members"), MAX_MEMBERS)
    hidden = hyper.get("hidden")
    if not isinstance(hidden, (list, tuple)) or not 1 <= len(hidden) <= MAX_LAYERS:
        raise RegistryError(f"{where}: hidden={hidden!r} must be a list of 1 to {MAX_LAYERS} "
                            "layer widths; refused before allocating the model")
    widths = [_whole(where, f"hidden[{i}]", w, MAX_WIDTH) for i, w in enumerate(hidden)]
    sizes = [_whole(where, "n_features_in", hyper.get("n_features_in"), MAX_FEATURES), *widths]
    n_out = 2 * _whole(where, "n_targets", hyper.get("n_targets"), MAX_TARGETS) + 1
    want = {f"layers.{i}.weight": (members, a, b)
            for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:]))}
    want["head.weight"] = (members, sizes[-1], n_out)
    for key, shape in want.items():
        got = tuple(getattr(state.get(key), "shape", ())) if isinstance(state, dict) else ()
        if got != shape:
            raise RegistryError(f"{where} describes {key} of shape {shape} (n_members="
                                f"{members}, hidden={widths}, n_features_in={sizes[0]}), but "
                                f"weights.pt holds {got or 'no such tensor'}: the two files "
                                "do not belong together; refused before allocating the model")


def npz_shapes(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """(shape, dtype) of every array of an .npz, read from the headers only.

    Parameters
    ----------
    path : pathlib.Path or str
        The .npz file.

    Returns
    -------
    dict of str to tuple of (tuple of int, numpy.dtype)
        Each array's name (without ".npy") with its shape and dtype.

    Raises
    ------
    zipfile.BadZipFile
        The file is not a zip archive (`check_gp_arrays` turns it into a RegistryError).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from rom.surrogate.bounds import npz_shapes
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np.savez(Path(d) / "a.npz", x=np.zeros((4, 2)))
    ...     npz_shapes(Path(d) / "a.npz")
    {'x': ((4, 2), dtype('float64'))}
    """
    out = {}
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            with zf.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                        else np.lib.format.read_array_header_2_0)
                shape, _, dtype = read(fh)
            out[info.filename.removesuffix(".npy")] = (tuple(shape), dtype)
    return out


def check_gp_arrays(path: Path) -> None:
    """A RegistryError unless gp.npz holds the GP's arrays with bounded, consistent shapes
    (at most MAX_GP_POINTS training points), judged from the headers before reading.

    Parameters
    ----------
    path : pathlib.Path or str
        The gp.npz file: ``x_mean``, ``x_scale`` (d,), ``x_train`` (n, d), ``y_train`` (n, t)
        and ``theta`` (t, at most d + 3), all numeric.

    Raises
    ------
    RegistryError
        Not a valid .npz, an array missing or not numeric, or shapes out of bounds or
        inconsistent.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from rom.surrogate.bounds import check_gp_arrays
    >>> with tempfile.TemporaryDirectory() as d:
    ...     np.savez(Path(d) / "gp.npz", x_mean=np.zeros(2), x_scale=np.ones(2),
    ...              x_train=np.zeros((5, 2)), y_train=np.zeros((5, 1)), theta=np.zeros((1, 4)))
    ...     check_gp_arrays(Path(d) / "gp.npz")
    ...     check_gp_arrays(Path(d) / "missing.npz")
    Traceback (most recent call last):
    ...
    rom.errors.RegistryError: ... is not a valid .npz of arrays (...)
    """
    try:
        shapes = npz_shapes(path)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise RegistryError(f"{path} is not a valid .npz of arrays ({exc})") from None
    need = ("x_mean", "x_scale", "x_train", "y_train", "theta")
    missing = [k for k in need if k not in shapes]
    if missing:
        raise RegistryError(f"{path} lacks the array(s) {missing}")
    for k, (_, dtype) in shapes.items():
        if dtype.kind not in "fiub":
            raise RegistryError(f"{path}: array {k!r} has dtype {dtype} (expected numbers)")
    xs, ys, theta = (shapes[k][0] for k in ("x_train", "y_train", "theta"))
    if len(xs) != 2 or len(ys) != 2 or len(theta) != 2:
        raise RegistryError(f"{path}: x_train {xs}, y_train {ys} and theta {theta} must be "
                            "2-D")
    where = str(path)
    n = _whole(where, "training points (x_train rows)", xs[0], MAX_GP_POINTS)
    d = _whole(where, "features (x_train columns)", xs[1], MAX_FEATURES)
    t = _whole(where, "targets (y_train columns)", ys[1], MAX_TARGETS + 1)
    if ys[0] != n or theta[0] != t or theta[1] > d + 3 or shapes["x_mean"][0] != (d,) \
            or shapes["x_scale"][0] != (d,):
        raise RegistryError(f"{path}: inconsistent GP arrays (x_train {xs}, y_train {ys}, "
                            f"theta {theta}, x_mean {shapes['x_mean'][0]}, x_scale "
                            f"{shapes['x_scale'][0]}); refused before allocating the model")


__all__ = ["MAX_GP_POINTS", "check_architecture", "npz_shapes", "check_gp_arrays"]
