"""The physics of a frame of design rows through the datasets' executor: in this process
(the compiled integrator on every core), or in blocks on an existing Dask scheduler, so that
a large verification runs on a cluster like a dataset does (`SCHEDULER=`)."""

from __future__ import annotations

import logging

import pandas as pd

from rom.evaluation import evaluate

log = logging.getLogger(__name__)


def _block(frame: pd.DataFrame, options: dict) -> pd.DataFrame:
    from data_gen.generate import _worker_threads

    threads = _worker_threads()
    if threads and options.get("method", "fast") == "fast":
        options = {**options, "solver_options": {**(options.get("solver_options") or {}),
                                                 "threads": threads}}
    return evaluate(frame, **options)


def evaluate_on(frame: pd.DataFrame, scheduler: str = "", block: int = 50,
                **evaluate_options) -> pd.DataFrame:
    """evaluate(frame, **evaluate_options), rows in order: here when `scheduler` is '', else
    in blocks of `block` rows on the Dask scheduler at that address (DatasetError when it
    cannot be reached).

    Parameters
    ----------
    frame : pandas.DataFrame
        Design rows, as ``rom.evaluate`` takes them.
    scheduler : str
        '' runs here; else the Dask scheduler's address ('tcp://host:port').
    block : int
        Rows per task on the scheduler; a frame of at most `block` rows runs here.
    **evaluate_options
        Passed to ``rom.evaluate`` (method, t_end_s, simulate, ...).

    Returns
    -------
    pandas.DataFrame
        ``rom.evaluate``'s rows, in the order of `frame`, on a fresh 0..n-1 index.

    Raises
    ------
    DatasetError
        The scheduler cannot be reached.
    InvalidOptionError, UnknownParameterError
        From ``rom.evaluate``.

    Examples
    --------
    >>> import pandas as pd
    >>> from data_gen.remote import evaluate_on
    >>> rows = evaluate_on(pd.DataFrame({"flow_lpm": [3.0, 9.0]}), simulate=False)
    >>> rows[["flow_lpm", "stability_margin", "status"]].round(3)
       flow_lpm  stability_margin status
    0       3.0            -0.188     ok
    1       9.0             0.135     ok
    >>> evaluate_on(big_frame, scheduler="tcp://10.0.0.5:8786")  # doctest: +SKIP
    """
    if not scheduler or len(frame) <= block:
        return evaluate(frame, **evaluate_options)
    from dask.distributed import Client

    from data_gen.generate import DatasetError

    try:
        client = Client(scheduler, timeout="30s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise DatasetError(f"cannot reach the Dask scheduler {scheduler!r} "
                           f"({type(exc).__name__}: {exc}); start it (`dask scheduler`) or "
                           "leave it empty to run here") from None
    try:
        parts = [frame.iloc[s:s + block] for s in range(0, len(frame), block)]
        futures = client.map(_block, parts, options=evaluate_options, pure=False)
        out = pd.concat(client.gather(futures), ignore_index=True)
    finally:
        client.close()
    log.info("%d physics runs on the Dask scheduler %s", len(frame), scheduler)
    return out


__all__ = ["evaluate_on"]
