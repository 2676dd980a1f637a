"""Issue #24: `spectrum` warns visibly when the surrogate extrapolates (summary, report, log),
flags the simulated bands outside their predicted 5-95 % interval, and its report's table is
a Markdown table."""
import logging

import numpy as np

from rom import Design
from studies.analyses.spectrum import spectrum


def test_inside_the_trained_space_there_is_no_warning_and_the_report_has_a_table(wb):
    r = spectrum(wb, Design(), simulate=False, name="inside")
    assert r.summary["in_domain"] is True and "warning" not in r.summary
    report = (r.folder / "report.md").read_text()
    assert "Warning" not in report
    assert "| band_hz | predicted_db | p05_db | p95_db |\n|---|---|---|---|" in report
    assert report.count("\n| ") >= 1 + len(r.table)


def test_an_extrapolation_warns_in_the_summary_the_report_and_the_log(wb, caplog):
    with caplog.at_level(logging.WARNING, logger="studies.analyses.spectrum"):
        r = spectrum(wb, {"flow_lpm": 15.0}, simulate=False, name="outside")
    assert r.summary["in_domain"] is False
    assert "surrogate extrapolates" in r.summary["warning"]
    assert "flow_lpm=15 is outside the trained range [2, 12]" in r.summary["warning"]
    assert "run without --no-simulate" in r.summary["warning"]
    assert "> **Warning:** the surrogate extrapolates" in (r.folder / "report.md").read_text()
    assert "surrogate extrapolates" in caplog.text


def test_simulated_bands_outside_their_interval_are_flagged(wb):
    r = spectrum(wb, {"orifice_diameter_mm": 2.5}, simulate=True, write=False)
    t = r.table
    above = t["simulated_db"] > t["p95_db"]
    below = t["simulated_db"] < t["p05_db"]
    assert ((t["flag"] == "above p95") == above).all()
    assert ((t["flag"] == "below p05") == below).all()
    assert ((t["flag"] == "") == ~(above | below)).all()
    assert r.summary["bands_outside_interval"] == int((above | below).sum())
    assert np.isfinite(t["simulated_db"]).all()
