"""The virtual test rig on tiny runs: the staircase reads the equilibrium at each step, the
ramp's onset and quench bracket the exact Hopf flow, the spectral test tells a self-excited
cycle from the forced ripple response, the step is the spec's transient, the measurement
format round-trips, and the command line works."""
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from rom import Design, evaluate
from rom.batch import prepare
from rom.errors import InvalidOptionError
from rom.physics.supply import FlowProfile
from rom.transient import opening_transient
from studies.measurements import read_measurements, write_measurements
from studies.rig.bench import as_measurements, rig_staircase
from studies.rig.procedures import hopf_flows, ramp, staircase, step
from studies.rig.run import run_profile
from studies.rig.transitions import changes

NOMINAL_40 = Design(fluid_temp_c=40.0)


def test_each_staircase_step_reads_its_equilibrium():
    flows = [9.0, 8.0, 10.0]  # margins of 0.1 and more: each step has settled by its half
    r = staircase(NOMINAL_40, flows, dwell_s=0.2, ripple=False)
    eq = evaluate([NOMINAL_40.replace(flow_lpm=q) for q in flows], simulate=False)
    assert r.steps["flow_lpm"].tolist() == flows
    np.testing.assert_allclose(r.steps["p_in_mpa"], eq["p_in_mpa"], rtol=2e-3)
    assert not r.steps["self_excited"].any()


def test_the_ramp_brackets_the_exact_hopf_flow():
    (hopf,) = hopf_flows(NOMINAL_40, 4.0, 9.0)
    assert hopf == pytest.approx(6.64, abs=0.05)  # the 6.6 L/min at 40 degC
    r = ramp(NOMINAL_40, hopf + 1.2, hopf - 1.2, 2.0)
    f = r.figures.iloc[0]
    assert f["onset_lpm"] < hopf < f["quench_lpm"]  # slow-passage delays on both legs
    assert f["quench_lpm"] - f["onset_lpm"] < 1.5
    assert set(r.events["leg"]) == {"down", "up"}
    with pytest.raises(InvalidOptionError, match="two flows"):
        ramp(NOMINAL_40, 5.0, 5.0, 1.0)


def test_the_forced_ripple_response_is_not_an_oscillation():
    """A peak-to-peak test would call the nominal's 5 % ripple response an oscillation; the
    spectral test does not, and it does call the 2.5 mm valve's limit cycle one."""
    designs = [Design(flow_lpm=9.0, ripple_pct=5.0), Design(orifice_diameter_mm=2.5)]
    prof = FlowProfile.constant(prepare(designs).params)
    run = run_profile(designs, prof, 0.4)
    late = run.windows[run.windows["t_s"] > 0.25]
    forced, cycle = late[late["design"] == 0], late[late["design"] == 1]
    assert forced["x_pp_mm"].min() > 0.05  # a visible forced swing ...
    assert not forced["self_excited"].any()  # ... that is not self-excited
    assert cycle["self_excited"].all()
    assert (cycle["tone_freq_hz"].median() - 880) ** 2 < 60 ** 2  # the 2.5 mm tone, ~881 Hz


def test_a_step_from_rest_is_the_opening_transient():
    a = step(NOMINAL_40, 0.0, 7.0).figures
    b = opening_transient(NOMINAL_40.replace(flow_lpm=7.0)).figures
    for c in ("overshoot_pct", "settling_ms", "rise_ms"):
        assert a[c][0] == b[c][0]


def test_debounced_changes():
    flag = np.array([0, 0, 1, 0, 1, 1, 1, 1, 0, 1, 1, 0, 0, 0], dtype=bool)
    assert changes(flag, 3) == [(4, True), (11, False)]


def test_staircase_figures_round_trip_through_the_measurement_format(tmp_path):
    r = staircase([NOMINAL_40, NOMINAL_40.replace(orifice_diameter_mm=2.5)], [0.0, 7.0],
                  dwell_s=0.2)
    rows = as_measurements(r.steps, [NOMINAL_40, NOMINAL_40.replace(orifice_diameter_mm=2.5)])
    assert len(rows) == 2  # the zero-flow step is no operating point
    path = write_measurements(rows, tmp_path / "rig.csv")
    m = read_measurements(path)
    assert m.n == 2 and list(m.designs["orifice_diameter_mm"]) == [1.8, 2.5]
    np.testing.assert_allclose(m.values["p_in_mpa"], rows["p_in_mpa"], rtol=1e-9)
    assert list(m.values["self_excited"]) == [0, 1]


def test_the_staircase_report_draws_measured_points(tmp_path):
    bench = pd.DataFrame({"flow_lpm": [6.0, 9.0], "fluid_temp_c": [40.0, 40.0],
                          "p_in_mpa": [1.9, 1.88], "spl_db": [80.0, 58.0]})
    write_measurements(bench, tmp_path / "bench.csv")
    r = rig_staircase(NOMINAL_40, [6.0, 9.0], dwell_s=0.2, measured=tmp_path / "bench.csv",
                      name="meas")
    assert (r.folder / "plots" / "pq_staircase.png").exists()
    assert (r.folder / "measurements.csv").exists() and r.extra["measured"].n == 2


def test_rig_command_line():
    out = subprocess.run([sys.executable, "-m", "poppet", "rig", "step", "nominal", "--from",
                          "0", "--to", "7", "--name", "cli-step"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "overshoot_pct" in out.stdout and "report:" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "poppet", "rig", "ramp", "nominal", "--rate",
                          "-1"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "rate_lpm_per_s" in bad.stderr


def test_rig_settings_are_checked():
    from rom.config import load_config
    from rom.errors import ConfigError

    with pytest.raises(ConfigError, match="command_ma"):
        load_config(None, ["rig.command_ma=[0.0, 8.0, 4.0]",
                           "rig.command_flow_lpm=[0.0, 12.0, 13.0]"])
    rc = load_config().rig
    assert rc.flow_lpm([-8, 0, 4]).tolist() == [12.0, 0.0, 6.0]


def test_a_rig_measurement_file_calibrates_as_written(tmp_path, monkeypatch):
    """The rig keeps the valves' model coefficients out of measurements.csv (a bench does
    not know them) and writes them beside it: the file then reads as a calibration input
    whose coefficient is free, and its notes name the designs."""
    import tomllib

    from studies.calibration.identifiability import check_data
    from studies.rig.bench import rig_staircase

    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path))
    valve = NOMINAL_40.replace(jet_force_coeff=0.6)
    r = rig_staircase([valve], [0.0, 5.0, 9.0], dwell_s=0.2, name="truth")
    m = read_measurements(r.folder / "measurements.csv")
    assert "jet_force_coeff" not in m.conditions and m.n == 2
    label = "fluid_temp_c=40, jet_force_coeff=0.6"
    assert set(pd.read_csv(r.folder / "measurements.csv")["note"]) == {label}
    truth = tomllib.loads((r.folder / "coefficients.toml").read_text())
    assert truth == {label: {"jet_force_coeff": 0.6}}
    from studies.calibration.priors import prior_from_text

    table = {"jet_force_coeff": prior_from_text("jet_force_coeff", "uniform(0.3, 0.9)")}
    keep, _ = check_data(m, table, {"jet_force_coeff"})
    assert "jet_force_coeff" in keep


def test_the_ramp_report_puts_the_continuation_beside_the_ramps(tmp_path, monkeypatch):
    """rig_ramp's figures carry the Hopf's criticality and the fold of cycles computed by
    continuation (rom.dynamics): the nominal at 40 degC is supercritical, and its narrow
    bistable interval ends at a fold just above the Hopf flow."""
    from studies.rig.bench import rig_ramp

    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path))
    r = rig_ramp([Design(fluid_temp_c=40.0)], 7.5, 6.0, 3.0, ripple=False, name="cont")
    f = r.figures.iloc[0]
    assert f["criticality"] == "supercritical"
    assert 6.642 < f["fold_lpm"] < 6.75
    assert "fold of cycles" in (r.folder / "report.md").read_text()
