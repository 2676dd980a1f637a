"""What the workbench shows a person: Markdown and text tables, progress that a terminal
draws as a bar and a log file gets as periodic lines, and the one log format."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TextIO

import pandas as pd

LOG_FORMAT = "%(asctime)s %(levelname)-7s %(name)s: %(message)s"
LOG_DATEFMT = "%Y-%m-%d %H:%M:%S"
_NOISY = ("distributed", "tornado", "bokeh", "numba", "matplotlib", "PIL")

log = logging.getLogger("rom.progress")


def configure_logging(level: int = logging.INFO) -> None:
    """One format for everything on stderr: the workbench's loggers, Dask's and Optuna's
    (Optuna's own handler is replaced by propagation to the root logger).

    Parameters
    ----------
    level : int
        Level of the root logger (a `logging` level, default INFO); the root's earlier
        handlers are removed.

    Examples
    --------
    >>> import logging
    >>> from rom.console import configure_logging
    >>> configure_logging(logging.WARNING)  # doctest: +SKIP
    """
    root = logging.getLogger()
    for h in list(root.handlers):
        root.removeHandler(h)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(LOG_FORMAT, LOG_DATEFMT))
    root.addHandler(handler)
    root.setLevel(level)
    quiet_noisy_loggers()
    if "optuna" in sys.modules:  # otherwise the search routes it when it imports optuna
        route_optuna_logging()


def route_optuna_logging() -> None:
    """Optuna's lines through the root logger (its own handler off), warnings only: the
    per-trial lines are the search's bar / progress log. Called where optuna is imported,
    so that other commands do not pay for importing it."""
    import optuna

    optuna.logging.disable_default_handler()
    optuna.logging.enable_propagation()
    optuna.logging.set_verbosity(logging.WARNING)


def quiet_noisy_loggers() -> None:
    """Warnings only from Dask, tornado, numba and matplotlib (call again after importing
    `distributed`: its import installs INFO handlers of its own)."""
    for name in _NOISY:
        logging.getLogger(name).setLevel(logging.WARNING)


def _cell(v: object, floatfmt: str) -> str:
    if isinstance(v, float):
        return format(v, floatfmt)
    return str(v)


def markdown_table(df: pd.DataFrame, floatfmt: str = ".4g") -> str:
    """A Markdown (GitHub pipe) table of a frame, without its index.

    Parameters
    ----------
    df : pandas.DataFrame
        The table; its columns are the header.
    floatfmt : str
        Format spec of float cells (other cells are str()).

    Returns
    -------
    str
        The table, one line per row, no trailing newline.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.console import markdown_table
    >>> print(markdown_table(pd.DataFrame({"design": ["a", "b"], "margin": [0.02055, -0.1878]})))
    | design | margin |
    |---|---|
    | a | 0.02055 |
    | b | -0.1878 |
    """
    head = "| " + " | ".join(map(str, df.columns)) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(_cell(v, floatfmt) for v in row) + " |"
            for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def text_table(df: pd.DataFrame, floatfmt: str = ".4g", indent: str = "  ") -> str:
    """Aligned plain-text table (for terminal summaries): numbers right, text left.

    Parameters
    ----------
    df : pandas.DataFrame
        The table; its columns are the header (the index is not shown).
    floatfmt : str
        Format spec of float cells (other cells are str()).
    indent : str
        Prefix of every line.

    Returns
    -------
    str
        Header, a rule of dashes and one line per row, no trailing newline.

    Examples
    --------
    >>> import pandas as pd
    >>> from rom.console import text_table
    >>> print(text_table(pd.DataFrame({"design": ["a", "b"], "margin": [0.02055, -0.1878]})))
      design   margin
      ------  -------
      a       0.02055
      b       -0.1878
    """
    cells = [[_cell(v, floatfmt) for v in row] for row in df.itertuples(index=False)]
    cols = [str(c) for c in df.columns]
    width = [max([len(c), *(len(r[j]) for r in cells)]) for j, c in enumerate(cols)]
    numeric = [pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c])
               for c in df.columns]

    def line(vals: list[str]) -> str:
        return indent + "  ".join(v.rjust(w) if num else v.ljust(w)
                                  for v, w, num in zip(vals, width, numeric)).rstrip()

    return "\n".join([line(cols), indent + "  ".join("-" * w for w in width),
                      *(line(r) for r in cells)])


def _duration(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class Progress:
    """A tqdm bar on a terminal; elsewhere (cron, a log file) an INFO line every
    `interval_s` and one at the end, with the rate and the time left.

    enabled: None = automatic (bar on a terminal, lines otherwise), False = silent.

    Parameters
    ----------
    total : int or None
        Number of items expected (None: unknown, no percentage or time left).
    desc : str
        What is counted, the start of every line.
    unit : str
        Name of one item.
    enabled : bool or None
        None: a bar on a terminal, log lines otherwise; True: always a bar; False: silent.
    interval_s : float
        Seconds between two log lines (without a bar).
    stream : file-like, optional
        Where the bar goes, and whose isatty() decides (default sys.stderr).

    Examples
    --------
    >>> from rom.console import Progress
    >>> with Progress(3, "designs", enabled=False) as bar:
    ...     bar.update(3)
    >>> bar.n
    3
    """

    def __init__(self, total: int | None, desc: str, unit: str = "it",
                 enabled: bool | None = None, interval_s: float = 15.0,
                 stream: TextIO | None = None) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.n = 0
        self.t0 = self._last = time.perf_counter()
        self.interval_s = interval_s
        self.postfix = ""
        stream = stream or sys.stderr
        self.silent = enabled is False
        self.bar: Any = None  # a tqdm bar (tqdm is untyped)
        if not self.silent and (enabled or _is_terminal(stream)):
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, desc=desc, unit=unit, file=stream, smoothing=0.1,
                            dynamic_ncols=True)

    def update(self, n: int = 1, postfix: str = "") -> None:
        """Count `n` more items done.

        Parameters
        ----------
        n : int
            Items done since the last update.
        postfix : str
            Text shown after the count (kept until a new one is given).
        """
        self.n += n
        self.postfix = postfix or self.postfix
        if self.bar is not None:
            if postfix:
                self.bar.set_postfix_str(postfix, refresh=False)
            self.bar.update(n)
        elif not self.silent and time.perf_counter() - self._last >= self.interval_s:
            self._log()

    def _log(self, final: bool = False) -> None:
        self._logged_n = self.n
        self._last = now = time.perf_counter()
        el = now - self.t0
        rate = self.n / el if el > 0 else 0.0
        done = f"{self.n}/{self.total}" if self.total else f"{self.n}"
        pct = f" ({100 * self.n / self.total:.0f}%)" if self.total else ""
        left = ""
        if not final and self.total and rate > 0 and self.n < self.total:
            left = f", about {_duration((self.total - self.n) / rate)} left"
        tail = f"; {self.postfix}" if self.postfix else ""
        log.info("%s: %s %s%s in %s, %.3g %s/s%s%s", self.desc, done, self.unit, pct,
                 _duration(el), rate, self.unit, left, tail)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        elif not self.silent and self.n and getattr(self, "_logged_n", None) != self.n:
            self._log(final=True)
        self.silent = True

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


@dataclass(frozen=True)
class Command:
    """A `poppet` subcommand an application declares (entry point group
    `poppet_workbench.commands`): its name, one-line help, examples, how it adds its
    arguments to an argparse parser, and what it runs (returning the exit code). The CLI
    adds --config/--set to every one.

    Attributes
    ----------
    name : str
        The subcommand's name (`poppet NAME`).
    help : str
        One-line help, also the subcommand's description.
    arguments : callable
        arguments(parser): adds the subcommand's options to its argparse parser.
    run : callable
        run(args) -> int: runs the subcommand with the parsed arguments, returns the exit code.
    examples : str
        Usage examples shown after the help (empty: none).

    Examples
    --------
    >>> from rom.console import Command
    >>> hello = Command("hello", "print a greeting", arguments=lambda parser: None,
    ...                 run=lambda args: print("hello") or 0)
    >>> hello.run(None)
    hello
    0
    """

    name: str
    help: str
    arguments: Callable[[argparse.ArgumentParser], object]
    run: Callable[[argparse.Namespace], int]
    examples: str = ""


__all__ = ["LOG_FORMAT", "LOG_DATEFMT", "configure_logging", "route_optuna_logging",
           "quiet_noisy_loggers", "markdown_table", "text_table", "Progress", "Command"]
