"""The explorer's tables as HTML (escaped; a row per quantity with a data-key attribute so a
test or a user's script can find it): the live predictions, the verification beside them,
the saved designs side by side, and the page's messages."""

from __future__ import annotations

from html import escape

import pandas as pd

from studies.explorer.predictions import Predictions
from studies.explorer.verify import Verification

STYLE = """<style>
table.explorer {border-collapse: collapse; font-size: 13px; margin: 2px 0 6px 0;}
table.explorer th, table.explorer td {border-bottom: 1px solid #ddd; padding: 3px 8px;
  text-align: left; vertical-align: top;}
table.explorer th {background: #f3f3f3;}
table.explorer td.value {font-weight: 600; font-variant-numeric: tabular-nums;}
table.explorer td.flag {color: #b35900;}
.verdict-PASS {color: #1a7f37; font-weight: 700;}
.verdict-FAIL {color: #c62828; font-weight: 700;}
.stale {color: #777; font-style: italic;}
</style>"""


def _td(text, cls: str = "") -> str:
    c = f' class="{cls}"' if cls else ""
    return f"<td{c}>{escape(str(text))}</td>"


def predictions_html(pred: Predictions) -> str:
    """The live predictions: quantity, value, spread (+- std or 5-95 %), unit, where it comes
    from, and a flag (e.g. above the spec's P(hard) threshold)."""
    head = ("<tr><th>quantity</th><th>value</th><th>± std / 5-95 %</th><th>unit</th>"
            "<th>from</th><th></th></tr>")
    body = []
    for key, r in pred.rows.iterrows():
        body.append(f'<tr data-key="{escape(str(key))}">' + _td(r["quantity"], "quantity")
                    + _td(r["value_text"], "value") + _td(r["spread_text"], "spread")
                    + _td(r["unit"], "unit") + _td(r["source"], "source")
                    + _td(r["flag"], "flag") + "</tr>")
    notes = "".join(f"<p class='note'>{escape(n)}</p>" for n in pred.notes)
    if not pred.learned:
        domain = ""
    elif pred.in_domain:
        domain = "<p class='domain ok'>inside the trained design space</p>"
    else:
        domain = ("<p class='domain outside' style='color:#b35900'><b>extrapolation:</b> "
                  + escape("; ".join(pred.outside)) + "</p>")
    return (STYLE + f"<table class='explorer predictions'>{head}{''.join(body)}</table>"
            + domain + notes)


def frame_html(df: pd.DataFrame, cls: str, index: bool = True) -> str:
    """A DataFrame of text as an escaped table; each row's data-key is its index."""
    cols = ([df.index.name or ""] if index else []) + [str(c) for c in df.columns]
    head = "<tr>" + "".join(f"<th>{escape(c)}</th>" for c in cols) + "</tr>"
    body = []
    for key, row in df.iterrows():
        cells = (_td(key, "key") if index else "") + "".join(_td(v) for v in row.to_numpy())
        body.append(f'<tr data-key="{escape(str(key))}">{cells}</tr>')
    return f"<table class='explorer {cls}'>{head}{''.join(body)}</table>"


def verification_html(v: Verification | None, current: bool, running: bool = False) -> str:
    """The verdict, its failures, the predicted and simulated figures at the design's point
    and the envelope figures; marked when it belongs to an earlier design."""
    if v is None:
        text = ("running the physics over the envelope..." if running else
                "not verified yet: press the button to run the physics over the envelope")
        return STYLE + f"<p class='verify-status'>{escape(text)}</p>"
    stale = "" if current else ("<p class='stale'>for an earlier design (the design has "
                                "changed since): press verify again</p>")
    failures = "".join(f"<li>{escape(f)}</li>" for f in v.failures)
    head = (f"<p class='verdict'>verdict: <span class='verdict-{escape(v.verdict)}'>"
            f"{escape(v.verdict)}</span> over {v.points} envelope points "
            f"({v.seconds:.1f} s)</p>")
    point = frame_html(v.point.set_index("quantity"), "verify-point")
    env = frame_html(v.envelope.set_index("figure"), "verify-envelope")
    return (STYLE + stale + head + (f"<ul class='failures'>{failures}</ul>" if failures else "")
            + "<p>at the design's own operating point:</p>" + point
            + "<p>over the envelope:</p>" + env)


def comparison_html(df: pd.DataFrame) -> str:
    if df.empty:
        return STYLE + "<p class='compare-status'>no saved designs: save the current one as A, " \
                       "B or C</p>"
    return STYLE + frame_html(df, "comparison")
