"""The design explorer without a browser: its view-model (`studies.explorer.Explorer`: state
in, tables and figure data out), the figures and tables it feeds, the page object's handling
of bad input, the server and the command line. The browser tests are test_explorer_ui.py."""

from __future__ import annotations

import argparse
import urllib.request

import numpy as np
import pytest

from rom import Design, evaluate
from studies.analyses import check, stability_map
from studies.explorer.explorer import Explorer
from studies.explorer.params import ExplorerError, nice_step, parameter_specs, with_value


@pytest.fixture
def ex(wb):
    return Explorer(wb)


def test_sliders_span_the_trained_ranges_and_the_rest_are_boxes(ex, wb):
    specs = {s.name: s for s in ex.specs}
    trained = wb.surrogate.features.ranges
    for name, (lo, hi) in trained.items():
        assert (specs[name].lo, specs[name].hi, specs[name].trained) == (lo, hi, True)
    boxes = [s for s in ex.specs if s.lo == s.hi]
    assert {s.name for s in boxes} == set(specs) - set(trained)
    assert specs["orifice_count"].integer and specs["orifice_count"].lo == 4
    assert set(ex.axis_choices) == set(trained)
    assert (ex.x, ex.y) == ("orifice_diameter_mm", "spring_rate_n_per_mm")
    assert nice_step(1.0, 3.0) == 0.01 and nice_step(800, 1600) == 5.0
    assert nice_step(0, 10, integer=True) == 1.0
    no_model = parameter_specs({}, {"orifice_diameter_mm": (1.0, 3.0)})
    assert no_model[0].name == "orifice_diameter_mm" and not no_model[0].trained


def test_a_bad_value_is_a_message_and_keeps_the_design(ex):
    before = ex.design
    for value, words in ((-1, "outside the valid range (0, 20] mm"),
                         ("abc", "is not a number"), (float("nan"), "not a finite number")):
        with pytest.raises(ExplorerError, match=None) as info:
            ex.set_value("orifice_diameter_mm", value)
        assert words in str(info.value) and "orifice_diameter_mm" in str(info.value)
        assert ex.design == before
    with pytest.raises(ExplorerError, match="must be an integer"):
        ex.set_value("orifice_count", 4.5)
    with pytest.raises(ExplorerError, match="unknown design parameter"):
        with_value(Design(), "orifice_diamter_mm", 2)
    assert ex.set_value("orifice_count", 6.0).orifice_count == 6  # typed as a float
    assert ex.set_value("fluid", "skydrol_ld4").fluid == "skydrol_ld4"


def test_predictions_are_the_models_with_their_uncertainty(ex, wb):
    d = Design(orifice_diameter_mm=2.2)
    ex.set_design(d)
    pred = ex.predictions()
    p = wb.predict(d, warn=False, spectrum=True).iloc[0]
    rows = pred.rows
    assert rows.loc["margin", "value"] == pytest.approx(p["stability_margin_mean"])
    # the hybrid model's margin is the exact linearization: shown as such, without a spread
    assert p["stability_margin_std"] == 0
    assert rows.loc["margin", "source"] == rows.loc["p_stable", "source"] == \
        "exact linearization"
    assert rows.loc["margin_rom", "value"] == pytest.approx(p["stability_margin_rom"])
    assert rows.loc["p_stable", "value"] == pytest.approx(p["p_stable"])
    assert rows.loc["p_hard", "value"] == pytest.approx(p["p_hard"])
    # the small model has no worst-case target: the spectrum model's OASPL, 5-95 %
    assert "no worst-case target" in rows.loc["noise", "quantity"]
    assert (rows.loc["noise", "low"], rows.loc["noise", "high"]) == \
        (pytest.approx(p["oaspl_proxy_db_p05"]), pytest.approx(p["oaspl_proxy_db_p95"]))
    assert rows.loc["band", "value"] == pytest.approx(p["band_200_800_db_mean"])
    rated = evaluate(d.replace(flow_lpm=7.0, fluid_temp_c=40.0), simulate=False)
    assert rows.loc["p_in_rated", "value"] == pytest.approx(rated["p_in_mpa"].iloc[0], 1e-9)
    assert pred.text("margin") == f"{rows.loc['margin', 'value']:.4g}"
    s = pred.spectrum
    assert len(s) == 27 and s["freq_hz"].is_monotonic_increasing
    assert s.loc[s["freq_hz"] == 800, "mean"].iloc[0] == pytest.approx(p["toct_800hz_db_mean"])
    assert (s["p05"] <= s["mean"]).all() and (s["mean"] <= s["p95"]).all()
    assert pred.in_domain and ex.predictions() is pred  # cached


def test_outside_the_trained_space_is_flagged_not_refused(ex):
    ex.set_value("orifice_diameter_mm", 3.5)
    ex.set_value("orifice_count", 6)
    out = ex.outside()
    assert out["orifice_diameter_mm"] == "orifice_diameter_mm = 3.5 outside the trained [1, 3]"
    assert "orifice_count" in out and "only saw 4" in out["orifice_count"]
    assert not ex.predictions().in_domain


def test_without_a_model_the_page_still_has_the_exact_figures(trained, monkeypatch):
    root, _ = trained
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    ex = Explorer("no-such-model")
    assert ex.wb is None
    assert "no-such-model" in ex.model_error and "poppet train" in ex.model_error
    pred = ex.predictions()
    assert list(pred.rows.index) == ["margin_rom", "p_in_rated"]
    assert pred.rows.loc["margin_rom", "value"] == pytest.approx(
        evaluate(Design(), simulate=False)["stability_margin"].iloc[0])
    assert pred.spectrum is None and "no model" in pred.notes[0] and not pred.learned
    assert ex.hard_band().p_hard is None
    assert ex.margin_map().margin.shape == (41, 41)  # on the configured design space
    with pytest.raises(ExplorerError, match="cannot be loaded"):
        ex.load_model("still-none")
    ex.load_model("default")
    assert ex.wb is not None and "margin" in ex.predictions().rows.index


def test_the_map_is_the_exact_rom_and_moving_along_an_axis_keeps_it(ex, wb):
    m = ex.margin_map()
    ref = stability_map("orifice_diameter_mm", "spring_rate_n_per_mm", Design(),
                        source="rom", grid=41, wb=wb, write=False).table
    assert m.margin.shape == (41, 41) and (m.xs[0], m.xs[-1]) == (1.0, 3.0)
    stop = ref["on_stop"].to_numpy(bool)
    assert np.allclose(m.margin.ravel()[~stop], ref["stability_margin"].to_numpy()[~stop])
    assert np.isnan(m.margin.ravel()[stop]).all() and m.on_stop.ravel().tolist() == list(stop)
    assert len(m.boundary) > 0
    ex.set_value("orifice_diameter_mm", 2.4)  # along x: only the marker moves
    assert ex.map_cached() == (True, False)
    assert ex.margin_map() is m and m.source == "rom"
    ex.set_value("spool_mass_g", 9.0)  # another parameter: another map
    assert ex.map_cached() == (False, False)
    ex.set_value("orifice_diameter_mm", 3.4)  # beyond the range: the map widens to hold it
    assert ex.margin_map().xs[-1] == pytest.approx(3.4)
    with pytest.raises(ExplorerError, match="both 'spool_mass_g'"):
        ex.set_axes("spool_mass_g", "spool_mass_g")
    with pytest.raises(ExplorerError, match="has no range"):
        ex.set_axes("orifice_count", "spool_mass_g")
    ex.set_axes("flow_lpm", "spool_mass_g")
    assert (ex.margin_map().x, ex.margin_map().y) == ("flow_lpm", "spool_mass_g")


def test_the_map_can_show_the_surrogates_margin_instead(ex, wb):
    assert ex.margin_map().title == "stability margin (exact ROM)"
    ex.set_map_source("surrogate")
    m = ex.margin_map()
    ref = stability_map("orifice_diameter_mm", "spring_rate_n_per_mm", Design(),
                        source="surrogate", grid=25, wb=wb, write=False).table
    stop = ref["on_stop"].to_numpy(bool)
    assert m.source == "surrogate" and m.margin.shape == (25, 25)
    assert np.allclose(m.margin.ravel()[~stop], ref["stability_margin"].to_numpy()[~stop])
    assert m.title == "stability margin (surrogate mean)"
    with pytest.raises(ExplorerError, match="choose one of"):
        ex.set_map_source("physics")
    assert Explorer(None).map_source == "rom"
    with pytest.raises(ExplorerError, match="needs a model"):
        Explorer(None).set_map_source("surrogate")


def test_the_hard_band_is_the_surrogates_where_it_was_trained(ex, wb):
    ex.set_value("orifice_diameter_mm", 3.4)  # the map reaches beyond the trained 3 mm
    band = ex.hard_band()
    ref = stability_map("orifice_diameter_mm", "spring_rate_n_per_mm", ex.design,
                        source="surrogate", grid=17, wb=wb, write=False,
                        x_range=(1.0, 3.4), y_range=(4.0, 12.0)).table
    p = ref["p_hard"].to_numpy().reshape(17, 17)
    beyond = band.xs > 3.0
    assert beyond.any() and np.isnan(band.p_hard[:, beyond]).all()
    assert np.allclose(band.p_hard[:, ~beyond], p[:, ~beyond])
    assert band.threshold == ex.limits.p_hard_max == 0.2
    with np.errstate(invalid="ignore"):
        assert (band.hard == (band.p_hard > 0.2)).all()
    ex.set_value("spool_mass_g", 20.0)  # the base design itself is outside: no band at all
    none = ex.hard_band()
    assert none.p_hard is None and "spool_mass_g = 20 outside the trained" in none.note


def test_pq_curves_and_the_rated_pressure(ex):
    ex.save("A")
    ex.set_value("orifice_diameter_mm", 2.5)
    q = ex.pq()
    cur = q[q["design"] == "current"]
    assert sorted(cur["fluid_temp_c"].unique()) == [0.0, 40.0, 80.0]
    assert sorted(q[q["design"] == "A"]["fluid_temp_c"].unique()) == [40.0]
    assert np.isfinite(cur["p_in_mpa"]).all()
    lim = ex.limits
    assert (lim.p_in_lo_mpa, lim.p_in_hi_mpa) == pytest.approx((1.899 * 0.85, 1.899 * 1.15),
                                                                 rel=1e-3)


def test_verify_is_the_check_over_the_envelope_beside_the_predictions(ex):
    ex.set_value("orifice_diameter_mm", 2.5)
    v = ex.verify()
    ref = check(ex.design, None, write=False).summary
    assert v.verdict == ref["verdict"] == "FAIL"
    assert "; ".join(v.failures) == ref["failures"] and v.points == ref["points"] == 45
    assert v.headline().startswith("FAIL over 45 envelope points")
    sim = evaluate(ex.design).iloc[0]
    point = v.point.set_index("quantity")
    assert point.loc["stability margin", "simulated"] == f"{sim['stability_margin']:.4g}"
    assert point.loc["stability margin", "predicted"] == ex.predictions().text("margin")
    assert point.loc["hard excitation (P(hard) / simulated)", "simulated"] == \
        ("yes" if sim["hard_excited"] else "no")
    # the small model predicts the OASPL at the point, not the worst of both attractors
    assert ex.predictions().noise_column == "oaspl_proxy_db"
    assert point.loc["noise (OASPL proxy)", "simulated"] == f"{sim['oaspl_proxy_db']:.3g}"
    assert point.loc["cockpit band 200-800 Hz", "simulated"] == \
        f"{sim['band_200_800_db']:.3g}"
    env = v.envelope.set_index("figure")["value"]
    assert env["self-excited points"] == f"{ref['self_excited_points']} of 45"
    assert len(v.spectrum) == 27
    assert ex.verification() is v and ex.verify() is v  # cached for this design
    ex.set_value("orifice_diameter_mm", 2.4)
    assert ex.verification() is None


def test_saved_designs_side_by_side(ex):
    assert ex.comparison().empty
    ex.save("A")
    ex.set_value("orifice_diameter_mm", 2.5)
    ex.save("B")
    with pytest.raises(ExplorerError, match="slot 'D'"):
        ex.save("D")
    c = ex.comparison()
    assert list(c.columns) == ["A", "B"]
    assert c.loc["design", "A"] == "nominal" and c.loc["design", "B"] == "orifice_diameter_mm=2.5"
    assert c.loc["stability margin", "B"] == ex.predictions().text("margin")
    assert c.loc["verdict (physics)", "A"] == "not verified"
    ex.verify()
    assert ex.comparison().loc["verdict (physics)", "B"] == "FAIL"


def test_design_files_round_trip_and_broken_ones_are_messages(ex, tmp_path):
    ex.set_value("orifice_diameter_mm", 2.2)
    data = ex.design_file()
    path = tmp_path / "d.toml"
    path.write_bytes(data)
    assert Design.from_toml(path) == ex.design and b"poppet explore" in data
    ex.set_design(Design())
    assert ex.load_design_file(data, "d.toml") == Design(orifice_diameter_mm=2.2)
    for content, words in ((b"[design\nx = 1", "broken.toml: not valid TOML"),
                           (b"[design]\norifice_diamter_mm = 2", "did you mean"),
                           (b"[design]\norifice_diameter_mm = -1", "outside the valid range"),
                           (b"", "broken.toml is empty"),
                           (b"\xff\xfe", "is not UTF-8 text"),
                           (b"[design]\nx = " + b"[" * 50 + b"]" * 50, "nested 50 deep"),
                           (b"#" * 1_000_001, "a design file is a few lines")):
        with pytest.raises(ExplorerError) as info:
            ex.load_design_file(content, "broken.toml")
        assert words in str(info.value) and "/tmp" not in str(info.value)
    assert ex.design == Design(orifice_diameter_mm=2.2)


def test_starting_points_include_the_paper_and_the_latest_search(ex, tmp_path, monkeypatch):
    points = ex.starting_points()
    assert list(points)[:5] == ["nominal", "paper 1.8 mm", "paper 2 mm", "paper 2.2 mm",
                                "paper 2.5 mm"]
    assert points["paper 2.5 mm"] == Design(orifice_diameter_mm=2.5)
    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "a"))
    Design(spring_rate_n_per_mm=5.0).to_toml(tmp_path / "a/search/s1/recommended.toml")
    (tmp_path / "a/search/s2").mkdir(parents=True)
    (tmp_path / "a/search/s2/recommended.toml").write_text("not toml [")  # skipped, logged
    points = ex.starting_points()
    assert points["latest search: s1"] == Design(spring_rate_n_per_mm=5.0)
    assert ex.start_from("latest search: s1") == Design(spring_rate_n_per_mm=5.0)
    with pytest.raises(ExplorerError, match="no starting point"):
        ex.start_from("paper 3 mm")


def test_figures_take_the_view_models_data(ex):
    from studies.explorer.render import MapFigure, PQFigure, SpectrumFigure

    m, band = ex.margin_map(), ex.hard_band()
    fig = MapFigure()
    fig.update(m, band)
    img = fig.margin.data
    assert img["image"][0] is m.margin and img["x"][0] == pytest.approx(1.0 - 0.025)
    assert fig.figure.xaxis[0].axis_label == "orifice_diameter_mm"
    assert fig.figure.x_range.end == pytest.approx(3.025)
    assert len(fig.hard.data["left"]) == int(np.nansum(band.hard))
    ex.save("A")
    fig.mark(1.8, 8.0, {"A": (2.0, 6.0)})
    assert fig.point.data == {"x": [1.8], "y": [8.0]} and fig.saved.data["slot"] == ["A"]
    sp = SpectrumFigure()
    sp.update(ex.predictions(), {"A": ex.saved["A"].predictions})
    assert list(sp.current.data["mean"]) == list(ex.predictions().spectrum["mean"])
    assert [i.label.value for i in sp.legend.items][-1] == "saved A"
    pq = PQFigure(ex.limits)
    pq.update(ex.pq(), ex.predictions().value("p_in_rated"))
    assert len(pq.lines[40.0].data["q"]) == 48 and pq.rated.data["q"] == [7.0]
    assert len(pq.slots["A"].data["q"]) == 48


def test_tables_are_escaped_and_keyed(ex):
    from studies.explorer.views import comparison_html, predictions_html

    html = predictions_html(ex.predictions())
    for key in ex.predictions().rows.index:
        assert f'data-key="{key}"' in html
    ex.save("A")
    c = ex.comparison()
    c.loc["design", "A"] = "<script>alert(1)</script>"
    assert "<script>" not in comparison_html(c) and "&lt;script&gt;" in comparison_html(c)


def test_the_page_object_shows_messages_not_tracebacks(ex):
    from studies.explorer.app import ExplorerPage

    page = ExplorerPage(ex)  # not served: callbacks run in place
    page._on_param("orifice_diameter_mm", -1)
    assert page.alert.visible and "outside the valid range" in page.alert.object
    assert page.widgets["orifice_diameter_mm"].box.value == 1.8
    page._on_param("orifice_diameter_mm", 2.5)
    assert not page.alert.visible and ex.design.orifice_diameter_mm == 2.5
    assert ex.predictions().text("margin").split()[0] in page.pred_pane.object
    page._on_param("orifice_diameter_mm", 3.5)
    assert page.widgets["orifice_diameter_mm"].slider.value == 3.0  # at its end, flagged
    assert page.widgets["orifice_diameter_mm"].slider.label.endswith("(extrapolated)")
    page.upload.filename = "bad.toml"
    page._on_upload(argparse.Namespace(new=b"[design"))
    assert "bad.toml: not valid TOML" in page.alert.object
    page.x_select.value = "spring_rate_n_per_mm"  # the map's y: the axes swap
    assert (ex.x, ex.y) == ("spring_rate_n_per_mm", "orifice_diameter_mm")
    assert page.y_select.value == "orifice_diameter_mm"
    page.model_input.value = "no-such-model"
    page._on_model()
    assert "cannot be loaded" in page.alert.object and ex.wb is not None


def test_the_figures_are_built_when_their_tab_is_first_shown(ex):
    """A page holds the map's figure only (fewer objects per session); the spectrum's and the
    p-Q's are built on their tab's first showing, with the current design's data."""
    from studies.explorer.app import ExplorerPage

    page = ExplorerPage(ex)
    f = page.figures
    assert f.map is not None and f.spectrum is None and f.pq is None
    page._on_param("orifice_diameter_mm", 2.2)
    f.tabs.active = 1
    assert f.spectrum is not None and f.pq is None
    assert list(f.spectrum.current.data["mean"]) == list(ex.predictions().spectrum["mean"])
    f.tabs.active = 2
    assert f.pq is not None
    drawn = {t: len(src.data["q"]) for t, src in f.pq.lines.items()}
    assert min(drawn.values()) > 10, drawn  # the current design's curves, drawn on opening
    built = f.spectrum
    f.tabs.active = 1  # shown again: the same figure
    assert f.spectrum is built


def test_the_server_serves_a_page_even_without_a_model(trained, monkeypatch):
    from studies.explorer.server import ExplorerServer

    root, _ = trained
    monkeypatch.setenv("ARTIFACTS_DIR", str(root))
    server = ExplorerServer(model="no-such-model", port=0).start()
    try:
        assert server.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(server.url, timeout=60) as r:
            body = r.read().decode()
        assert r.status == 200 and "Poppet design explorer" in body
        assert server.workbench() is None and server.explorers[-1].model_error
        with pytest.raises(OSError, match="cannot serve"):
            ExplorerServer(model="no-such-model", port=server.port).start()
    finally:
        server.stop()
    with pytest.raises(ExplorerError, match="port 70000"):
        ExplorerServer(port=70000)


def test_the_command_line(tmp_path, capsys):
    from studies.explorer import cli

    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    args = p.parse_args([])
    # the model's default is the valve type's: 'default' for the poppet, 'dsrv' for a dsrv
    assert (args.model, args.port, args.design, args.no_browser) == (None, 5006, None, False)
    assert args.host == "127.0.0.1"  # this machine only, unless asked
    args = p.parse_args(["--model", "m", "--port", "0", "--design", "d.toml", "--no-browser"])
    assert (args.model, args.port, args.design, args.no_browser) == ("m", 0, "d.toml", True)
    bad = tmp_path / "bad.toml"
    bad.write_text("[design]\norifice_diameter_mm = -1\n")
    assert cli.run(p.parse_args(["--design", str(bad), "--no-browser"])) == 2
    assert "outside the valid range" in capsys.readouterr().err
    assert cli.run(p.parse_args(["--port", "70000", "--no-browser"])) == 2
    assert "port 70000" in capsys.readouterr().err
    assert cli.run(p.parse_args(["--valve", "gate", "--no-browser"])) == 2
    assert "'gate' is not a registered valve type" in capsys.readouterr().err
    good = tmp_path / "good.toml"
    good.write_text("[design]\norifice_diameter_mm = 2\n")
    assert cli.run(p.parse_args(["--valve", "dsrv", "--design", str(good)])) == 2
    assert "--valve dsrv but" in capsys.readouterr().err
