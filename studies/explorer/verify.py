""""Verify with physics": the full model over the operating envelope against the functional
spec (`studies.analyses.check`: a verdict that names each failure), and at the design's own
operating point beside what the surrogate predicted there. Seconds of work: the page runs it
in the background."""

from __future__ import annotations

import logging
import re
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from rom import Design, evaluate
from studies.analyses import check
from studies.explorer.predictions import Predictions, fmt

log = logging.getLogger(__name__)
SIM_BAND = re.compile(r"^toct_(\d+(?:p\d+)?)hz_db$")


@dataclass(frozen=True)
class Verification:
    """verdict: PASS or FAIL over the envelope; failures: one sentence per failed requirement;
    point: quantity, predicted, simulated, unit at the design's own operating point; envelope:
    figure, value over the envelope; spectrum: the simulated 1/3-octave bands (freq_hz,
    level_db) at the design's point.

    Attributes
    ----------
    design : Design
        The design verified.
    verdict : str
        ``"PASS"`` or ``"FAIL"`` over the envelope.
    failures : tuple of str
        One sentence per failed requirement.
    point : pandas.DataFrame
        quantity, predicted, simulated, unit at the design's operating point (`point_table`).
    envelope : pandas.DataFrame
        figure, value over the envelope (`envelope_table`).
    spectrum : pandas.DataFrame
        freq_hz, level_db: the simulated 1/3-octave bands at the design's point.
    points : int
        The number of envelope points simulated.
    seconds : float
        The wall time of the verification [s].

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.verify import verify
    >>> verify(Design()).headline()  # doctest: +SKIP
    """

    design: Design
    verdict: str
    failures: tuple[str, ...]
    point: pd.DataFrame
    envelope: pd.DataFrame
    spectrum: pd.DataFrame
    points: int
    seconds: float

    def headline(self) -> str:
        """The verdict in one line: the verdict, the number of envelope points, the time
        taken and the failures.

        Returns
        -------
        str
            E.g. 'FAIL over 45 envelope points (1.4 s): worst OASPL proxy ...'.
        """
        head = f"{self.verdict} over {self.points} envelope points ({self.seconds:.1f} s)"
        return head + (": " + "; ".join(self.failures) if self.failures else "")


def _yes(v) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "n/a"
    return "yes" if bool(v) else "no"


def point_table(pred: Predictions | None, sim: pd.Series, p_in_rated_sim: float
                ) -> pd.DataFrame:
    """Predicted (as on the page) and simulated figures at the design's operating point.

    Parameters
    ----------
    pred : Predictions or None
        The page's predictions of the design; None: every predicted cell "n/a".
    sim : pandas.Series
        The design's row of `rom.evaluate` (simulated).
    p_in_rated_sim : float
        The simulated inlet pressure at rated flow [MPa].

    Returns
    -------
    pandas.DataFrame
        quantity, predicted, simulated, unit (text): margin, exact margin, stable, hard
        excitation, noise, cockpit band, inlet pressure at rated flow.

    Examples
    --------
    >>> from rom import Design, evaluate
    >>> from studies.explorer.verify import point_table
    >>> point_table(None, evaluate(Design()).iloc[0], 1.9)  # doctest: +SKIP
    """
    rows = pred.rows if pred is not None else pd.DataFrame(columns=["value_text"])

    def predicted(key):
        return pred.text(key) if key in rows.index else "n/a"

    worst = pred is None or pred.noise_column == "oaspl_worst_db"
    noise = sim["oaspl_worst_db"] if worst else sim["oaspl_proxy_db"]
    out = [("stability margin", predicted("margin"), fmt(sim["stability_margin"]), "-"),
           ("stability margin (exact ROM)", predicted("margin_rom"),
            fmt(sim["stability_margin"]), "-"),
           ("stable (P(stable) / simulated)", predicted("p_stable"),
            _yes(not bool(sim["self_excited"])) if sim["status"] == "ok" else "n/a", ""),
           ("hard excitation (P(hard) / simulated)", predicted("p_hard"),
            _yes(sim["hard_excited"]), ""),
           ("noise (OASPL proxy" + (", worst of both attractors)" if worst else ")"),
            predicted("noise"), fmt(noise, 3), "dB(A)"),
           ("cockpit band 200-800 Hz", predicted("band"),
            fmt(sim["band_worst_db" if worst else "band_200_800_db"], 3), "dB"),
           ("inlet pressure at rated flow", predicted("p_in_rated"), fmt(p_in_rated_sim),
            "MPa")]
    return pd.DataFrame(out, columns=["quantity", "predicted", "simulated", "unit"])


def envelope_table(summary: dict) -> pd.DataFrame:
    """The envelope figures of a check, as rows of text.

    Parameters
    ----------
    summary : dict
        A check's summary (`studies.analyses.check`): verdict, worst_oaspl_db, worst_point,
        the self-, hard-excited and on-stop point counts, min_valve_margin, the inlet
        pressure range, stroke reserve, cracking pressure, failed_points, and optionally
        overshoot_pct and settling_ms.

    Returns
    -------
    pandas.DataFrame
        figure, value (text).

    Examples
    --------
    >>> from rom import Design
    >>> from studies.analyses import check
    >>> from studies.explorer.verify import envelope_table
    >>> envelope_table(check(Design(), None, write=False).summary)  # doctest: +SKIP
    """
    s = summary
    rows = [("verdict", s["verdict"]),
            ("worst OASPL proxy [dB(A)]", f"{fmt(s['worst_oaspl_db'], 3)} at "
             f"{s['worst_point']}"),
            ("self-excited points", f"{s['self_excited_points']} of {s['points']}"),
            ("hard-excited points", f"{s['hard_excited_points']} of {s['points']}"),
            ("on the stroke limit", f"{s['on_stop_points']} points"),
            ("least valve margin", fmt(s["min_valve_margin"])),
            ("inlet pressure [MPa]", f"{fmt(s['p_in_min_mpa'])} - {fmt(s['p_in_max_mpa'])}"),
            ("stroke reserve at rated flow", fmt(s["stroke_reserve_rated"], 3)),
            ("cracking pressure [MPa]", fmt(s["cracking_pressure_mpa"])),
            ("opening overshoot [%]", fmt(s.get("overshoot_pct"), 3)),
            ("opening settling [ms]", fmt(s.get("settling_ms"), 3)),
            ("failed simulations", str(s["failed_points"]))]
    return pd.DataFrame(rows, columns=["figure", "value"])


def simulated_spectrum(sim: pd.Series) -> pd.DataFrame:
    """The simulated 1/3-octave bands of one row of `rom.evaluate`.

    Parameters
    ----------
    sim : pandas.Series
        The row (its toct_*hz_db columns).

    Returns
    -------
    pandas.DataFrame
        freq_hz, level_db [dB], by frequency.

    Examples
    --------
    >>> import pandas as pd
    >>> from studies.explorer.verify import simulated_spectrum
    >>> row = pd.Series({"toct_250hz_db": 50.0, "toct_31p5hz_db": 40.0, "p_in_mpa": 1.9})
    >>> simulated_spectrum(row).values.tolist()
    [[31.5, 40.0], [250.0, 50.0]]
    """
    bands = [(float(m.group(1).replace("p", ".")), float(sim[c]))
             for c in sim.index if (m := SIM_BAND.match(c))]
    return pd.DataFrame(sorted(bands), columns=["freq_hz", "level_db"])


def _number(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def verify(design: Design, pred: Predictions | None = None) -> Verification:
    """The physics of `design`: over the envelope with the spec's verdict, and at its own
    operating point beside `pred` (the page's predictions of the same design).

    Parameters
    ----------
    design : Design
        A poppet design.
    pred : Predictions, optional
        The page's predictions of it; default none (the predicted column "n/a").

    Returns
    -------
    Verification
        The verdict, failures, point and envelope tables and the simulated spectrum.

    Raises
    ------
    InvalidDesignError
        A design value outside its valid range.

    Examples
    --------
    >>> from rom import Design
    >>> from studies.explorer.verify import verify
    >>> verify(Design()).verdict  # doctest: +SKIP
    """
    t0 = time.perf_counter()
    result = check(design, None, write=False)
    summary = result.summary
    sim = evaluate(design).iloc[0]
    failures = tuple(f for f in str(summary.get("failures") or "").split("; ") if f)
    seconds = time.perf_counter() - t0
    log.info("verified %r in %.1f s: %s", design, seconds, summary["verdict"])
    return Verification(design, str(summary["verdict"]), failures,
                        point_table(pred, sim, _number(summary.get("p_in_rated_mpa"))),
                        envelope_table(summary), simulated_spectrum(sim),
                        int(summary["points"]), seconds)


__all__ = ["SIM_BAND", "Verification", "point_table", "envelope_table", "simulated_spectrum",
           "verify"]
