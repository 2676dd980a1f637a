"""The output schema of `evaluate` (docs/outputs.md): every column's unit and meaning, in order.
One home: the dataset store, the docs and the plots read their units from here."""

from __future__ import annotations

from collections.abc import Iterable

from rom.physics.bands import BAND_COLUMNS, NOMINAL_HZ
from rom.status import describe as describe_status

PROXY = "dB(A) re 20 uPa, proxy"
OUTPUT_SCHEMA: dict[str, tuple[str, str]] = {
    "status": ("code", describe_status()),
    "message": ("text", "why a row failed ('' when ok)"),
    "x_eq_mm": ("mm", "spool opening at equilibrium (mean flow, no ripple)"),
    "p_in_mpa": ("MPa", "inlet pressure p1 at equilibrium (cracking pressure plus override)"),
    "on_stop": ("bool", "the equilibrium lies on the stroke limit"),
    "cracking_pressure_mpa": ("MPa", "p_t + K x0 / A1: the inlet pressure at which the spool "
                                     "leaves the seat at vanishing flow (docs/physics.md §6.1)"),
    "stroke_reserve": ("-", "1 - x_eq / X at the row's flow: how far the spool stays off its "
                            "stroke limit (<= 0: on it, a fixed orifice that no longer "
                            "regulates)"),
    "margin_mode": ("mode", "'valve' or 'contact': the mode the stability margin comes from; "
                            "on a stop it is the penalty contact's, whose damping is "
                            "contact_damping_ratio's, not the valve's"),
    "stability_margin": ("-", "minimum damping ratio -Re(lambda)/|lambda| over the eigenvalues of "
                               "the linearized 5-state model (> 0: linearly stable)"),
    "freq_hz": ("Hz", "frequency of the mode that sets the margin"),
    "sigma_max_per_s": ("1/s", "largest real part of the eigenvalues"),
    "paper_k2_n_per_m": ("N/m", "stiffness K2 of the paper's ROM, Eq. (37)"),
    "paper_xi": ("-", "damping ratio of the paper's ROM, Eq. (37)"),
    "paper_omega_hz": ("Hz", "natural frequency of the paper's ROM, Eq. (37)"),
    "paper_criterion_ok": ("bool", "the paper's criterion Aor < A1 sin(alpha)"),
    "x_pp_mm": ("mm", "peak-to-peak spool travel over the window (run from rest)"),
    "impacts": ("count", "seat and stop contacts in the window (run from rest)"),
    "p2_rms_kpa": ("kPa", "rms of the p2 fluctuation (run from rest)"),
    "p3_rms_kpa": ("kPa", "rms of the p3 fluctuation (run from rest)"),
    "p_in_mean_mpa": ("MPa", "time-mean inlet pressure p1 over the window (run from rest): "
                             "what a bench's gauge reads, still or oscillating"),
    "p_in_pp_mpa": ("MPa", "peak-to-peak of p1 over the window (run from rest): the inlet "
                           "pulsation the hydraulic system sees"),
    "oaspl_proxy_db": (PROXY, "A-weighted level of p3, 20 Hz-10 kHz (run from rest)"),
    "band_200_800_db": (PROXY, "A-weighted level of p3, 1/3-octave bands 200-800 Hz"),
    "peak_freq_hz": ("Hz", "frequency of the largest p3 PSD peak (run from rest)"),
    "self_excited": ("bool", "the motion is sustained once the ripple is switched off"),
    "free_run_zeta": ("-", "apparent damping ratio of the ripple-free continuation"),
    "hard_excited": ("bool", "linearly stable, yet a run released from the stroke limit with "
                             "the ripple off keeps chattering (x_pp over its last 10 ms, at "
                             "0.15 s, > 30 % of the stroke)"),
    "oaspl_worst_db": (PROXY, "worst OASPL proxy of the run from rest and the run released "
                              "from the stroke limit (ripple on): the noise to plan for"),
    "band_worst_db": (PROXY, "worst 200-800 Hz band level of the same two runs"),
    "released_x_pp_mm": ("mm", "x peak-to-peak the ripple-off released run sustains (its last "
                               "10 ms, at 3/4 t_end; linearly stable designs only)"),
    "released_impacts": ("count", "contacts of the ripple-off released run in that window"),
    "released_oaspl_db": (PROXY, "OASPL proxy of the ripple-on released run"),
    "released_band_db": (PROXY, "200-800 Hz band level of the ripple-on released run"),
    "released_p_in_mean_mpa": ("MPa", "time-mean p1 of the ripple-on released run (the other "
                                      "attractor's regulation; linearly stable designs)"),
    "released_p_in_pp_mpa": ("MPa", "peak-to-peak p1 of the ripple-on released run"),
    "p_in_pp_worst_mpa": ("MPa", "the larger inlet pulsation of the two runs: the pulsation "
                                 "to plan for"),
}
# The p3 spectrum of the run from rest (rom.physics.bands): 1/3-octave band levels and tones.
SPECTRUM_SCHEMA: dict[str, tuple[str, str]] = {
    **{name: (PROXY, f"A-weighted level of p3 in the 1/3-octave band {nominal:g} Hz (IEC "
                     "61260-1, base 10), no background (a broadband level adds it once); "
                     "floored at -20 dB")
       for name, nominal in zip(BAND_COLUMNS, NOMINAL_HZ)},
    "tone_freq_hz": ("Hz", "fundamental of the limit cycle (largest peak of the spool motion's "
                           "PSD, refined); self-excited designs only"),
    "tone_h1_db": (PROXY, "level of the limit cycle's fundamental line in p3 (+-2 Welch bins, "
                          "+-40 Hz: a line closer than that to another includes it)"),
    "tone_h2_db": (PROXY, "level of its second harmonic"),
    "tone_h3_db": (PROXY, "level of its third harmonic"),
    "ripple_line_db": (PROXY, "level of the p3 line at the ripple frequency (every design)"),
}
OUTPUT_SCHEMA.update(SPECTRUM_SCHEMA)
SPECTRUM_COLUMNS: tuple[str, ...] = tuple(SPECTRUM_SCHEMA)
OUTPUT_COLUMNS: tuple[str, ...] = tuple(OUTPUT_SCHEMA)
# Columns added after datasets existed: older datasets still load without them.
FUNCTION_COLUMNS = ("cracking_pressure_mpa", "stroke_reserve", "margin_mode")
# the time-mean inlet pressure and its pulsation on both attractors (regulation as a bench
# sees it)
INLET_COLUMNS = ("p_in_mean_mpa", "p_in_pp_mpa", "released_p_in_mean_mpa",
                 "released_p_in_pp_mpa", "p_in_pp_worst_mpa")
OPTIONAL_COLUMNS: tuple[str, ...] = (*SPECTRUM_COLUMNS, *FUNCTION_COLUMNS, *INLET_COLUMNS)
# The opening transient (rom.transient; evaluate(transient=True), the spec check): not in
# the datasets.
TRANSIENT_SCHEMA: dict[str, tuple[str, str]] = {
    "overshoot_pct": ("%", "opening transient (0 -> the row's flow in 1 ms from rest, ripple "
                           "off): 100 (max p1 - p1_eq) / (p1_eq - p_t)"),
    "rise_ms": ("ms", "opening transient: p1 from 10 % to 90 % of p1_eq - p_t"),
    "settling_ms": ("ms", "opening transient: the last time |p1 - p1_eq| exceeds 2 % of "
                          "p1_eq - p_t (NaN: still oscillating at 100 ms)"),
    "settled": ("bool", "opening transient: p1 is inside the 2 % band at the end of the run"),
    "p1_peak_mpa": ("MPa", "opening transient: the highest inlet pressure"),
}
# Columns a dataset or an evaluate() result carries besides the design and the outputs.
BOOKKEEPING_SCHEMA: dict[str, tuple[str, str]] = {
    "sample_id": ("id", "stable id of the sampled design"),
    "eval_seconds": ("s", "wall time per design of its chunk"),
    "fluid": ("name", "fluid model"),
    "flow_force": ("model", "steady flow-force model"),
}
OUTPUT_UNITS: dict[str, str] = {k: v[0] for k, v in {**OUTPUT_SCHEMA, **TRANSIENT_SCHEMA,
                                                     **BOOKKEEPING_SCHEMA}.items()}


def units_of(columns: Iterable[str]) -> dict[str, str]:
    """Unit of each column: design parameters from the field table, outputs from here.

    Parameters
    ----------
    columns : iterable of str
        Column names (design parameters, outputs or bookkeeping columns).

    Returns
    -------
    dict of str to str
        Column -> unit ('' for a column that is not known).

    Examples
    --------
    >>> from rom.schema import units_of
    >>> units_of(["flow_lpm", "x_eq_mm", "status", "note"])
    {'flow_lpm': 'L/min', 'x_eq_mm': 'mm', 'status': 'code', 'note': ''}
    """
    from rom.design import FIELD_BY_NAME

    return {c: FIELD_BY_NAME[c].unit if c in FIELD_BY_NAME else OUTPUT_UNITS.get(c, "")
            for c in columns}


def _output_rows() -> list[tuple[str, str, str]]:
    return [(name, unit, meaning) for name, (unit, meaning) in
            {**OUTPUT_SCHEMA, **TRANSIENT_SCHEMA, **BOOKKEEPING_SCHEMA}.items()]


def describe_outputs() -> str:
    """Every output column of `evaluate` and the dataset, with its unit and meaning.

    Returns
    -------
    str
        One line per column: name, unit, meaning (docs/outputs.md is its Markdown form).

    Examples
    --------
    >>> from rom import describe_outputs
    >>> print(describe_outputs().splitlines()[0].split()[0])
    status
    """
    rows = _output_rows()
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    return "\n".join(f"{n:<{w0}}  {u:<{w1}}  {m}" for n, u, m in rows)


def outputs_markdown() -> str:
    """docs/outputs.md (generated: `poppet describe outputs --markdown > docs/outputs.md`; a
    test keeps the file equal to this).

    Returns
    -------
    str
        The Markdown page: the output columns' table, then the design parameters' table
        (`parameters_markdown`).

    Examples
    --------
    >>> from rom.schema import outputs_markdown
    >>> print(outputs_markdown().splitlines()[0])
    # Outputs and design parameters
    """
    lines = ["# Outputs and design parameters", "",
             "Generated from `rom/schema.py` and `rom/design.py` by "
             "`poppet describe outputs --markdown > docs/outputs.md`; do not edit by hand "
             "(a test compares the two). The model behind them: [model.md](model.md).", "",
             "## Output columns of `evaluate()` and of the dataset", "",
             "Levels marked *proxy* are A-weighted levels of the return-chamber pressure p3 "
             "minus a constant transmission loss of 100 dB, plus a 40 dB background: "
             "uncalibrated, meaningful as differences between designs.", "",
             "| column | unit | meaning |", "|---|---|---|"]
    lines += [f"| `{n}` | {u} | {m} |" for n, u, m in _output_rows()]
    lines += ["", "## Design parameters", "", parameters_markdown(), ""]
    return "\n".join(lines)


def parameters_markdown() -> str:
    """The design parameters as a Markdown table (docs/outputs.md).

    Returns
    -------
    str
        One row per design parameter: symbol, unit, nominal, valid range, role, meaning; the
        option fields (fluid, flow_force) last.

    Examples
    --------
    >>> from rom.schema import parameters_markdown
    >>> print(parameters_markdown().splitlines()[2])
    | `orifice_diameter_mm` | d_or | mm | 1.8 | (0, 20] | design | diameter of each return orifice |
    """
    from rom.design import FIELDS, OPTION_FIELDS, ROLE_OF

    lines = ["| parameter | symbol | unit | nominal | valid range | role | meaning |",
             "|---|---|---|---|---|---|---|"]
    for f in FIELDS:
        why = f" ({f.reason})" if f.reason else ""
        left = "(" if f.lo_open else "["
        lines.append(f"| `{f.name}` | {f.symbol} | {f.unit} | {f.default:g} | "
                     f"{left}{f.lo:g}, {f.hi:g}] | {ROLE_OF[f.name]} | "
                     f"{f.description}{why} |")
    for key, (default, allowed) in OPTION_FIELDS.items():
        lines.append(f"| `{key}` | | | {default} | {', '.join(allowed)} | design | {key} model |")
    return "\n".join(lines)


__all__ = ["PROXY", "OUTPUT_SCHEMA", "SPECTRUM_SCHEMA", "SPECTRUM_COLUMNS", "OUTPUT_COLUMNS",
           "FUNCTION_COLUMNS", "INLET_COLUMNS", "OPTIONAL_COLUMNS", "TRANSIENT_SCHEMA",
           "BOOKKEEPING_SCHEMA", "OUTPUT_UNITS", "units_of", "describe_outputs",
           "outputs_markdown", "parameters_markdown"]
