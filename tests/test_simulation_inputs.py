"""Winds, sensors, mode freezing and the ``gnc-slosh simulate`` command (issue 26)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gnc_slosh import load_vehicle
from gnc_slosh.cli import main
from gnc_slosh.description.scenario import WindSpec, Gust
from gnc_slosh.simulation import prepare, simulate
from gnc_slosh.simulation.wind import gust_shape, scenario_wind


def test_gust_shape_closed_form():
    """1-cos gust (MIL-F-8785C discrete gust, ramp and fall of equal length): 0 at both ends
    with zero slope, peak 1 at l/2, mean 1/2 over the gust (trapezoid rule on 20001 points,
    1e-8); zero outside."""
    ln = 300.0
    s = np.linspace(0.0, ln, 20001)
    g = gust_shape(s, ln)
    assert g[0] == 0.0 and abs(g[-1]) < 1e-15
    assert gust_shape(np.array([ln / 2]), ln)[0] == pytest.approx(1.0, abs=1e-15)
    assert np.trapezoid(g, s) / ln == pytest.approx(0.5, abs=1e-8)
    assert np.all(gust_shape(np.array([-1.0, ln + 1.0]), ln) == 0.0)
    slope = np.diff(g[:3]) / np.diff(s[:3])
    assert np.all(np.abs(slope) < 1e-4)


def test_wind_sum_and_projection():
    """Steady + profile (linear in altitude, held beyond its ends) + gust; with projection
    'normal' the lateral wind is W sin(gamma), sin(gamma) = (dh/dt)/V from the trajectory
    (finite differences of the trajectory, 1e-3); a tailwind (W > 0) gives v_wind > 0."""
    spec = WindSpec(steady=2.0, profile_altitude=np.array([0.0, 1000.0]),
                    profile_wind=np.array([0.0, 10.0]),
                    gusts=(Gust(amplitude=4.0, length=100.0, onset_altitude=2000.0),))
    w = scenario_wind(spec)
    assert w(np.array([0.0]), np.array([500.0]))[0] == pytest.approx(7.0)
    assert w(np.array([0.0]), np.array([5000.0]))[0] == pytest.approx(12.0)
    assert w(np.array([0.0]), np.array([2050.0]))[0] == pytest.approx(16.0)
    v = load_vehicle("vehicles/expendable.toml")
    sim = prepare(v, {"time": {"start": 60.0, "end": 61.0}, "wind": {"steady": 10.0}})
    tr = v.trajectory
    i = int(np.searchsorted(tr.t, 60.0))
    hdot = (tr.altitude[i + 1] - tr.altitude[i - 1]) / (tr.t[i + 1] - tr.t[i - 1])
    assert sim.wind_at(np.array([60.0]))[0] == pytest.approx(10.0 * hdot / tr.airspeed[i],
                                                              rel=1e-3)


def test_sensor_noise_is_seeded_per_sample():
    """IMU noise from default_rng([seed, sample index]): sample 0 of a batch is bit-identical
    to the single run, sample 1 differs; the same seed gives the same run."""
    sc = {"time": {"start": 60.0, "end": 61.0}, "controller": "expendable_tuned_controller",
          "sensors": {"theta_imu_noise": 1e-4, "theta_dot_imu_noise": 1e-3, "seed": 4}}
    v = load_vehicle("vehicles/expendable.toml")
    one = simulate(v, sc)
    two = simulate(v, sc, samples=2)
    np.testing.assert_array_equal(two["theta"][0], one["theta"])
    assert not np.array_equal(two["theta"][1], one["theta"])
    np.testing.assert_array_equal(simulate(v, sc)["delta_tvc"], one["delta_tvc"])


def test_mode_freezing_keeps_states_continuous():
    """A tank crossing min_fill_ratio x radius mid-run (RP-1 of the expendable with
    min_fill_ratio = 2: near 125 s): its slosh masses go smoothly to zero (PCHIP, never
    negative), the state layout is unchanged and the attitude rate shows no step at the event:
    its largest frame-to-frame change within 1 s of the event is below 3x the largest
    elsewhere in the run."""
    v = dataclasses.replace(load_vehicle("vehicles/expendable.toml"), min_fill_ratio=2.0)
    r = simulate(v, {"time": {"start": 118.0, "end": 132.0},
                     "controller": "expendable_tuned_controller",
                     "initial": {"slosh_RP1_1": 0.1, "theta": 0.002}})
    k = r.slosh_names.index("RP1_1")
    act = r.slosh_active[:, k]
    assert act[0] and not act[-1]
    t_event = r.t[np.argmax(~act)]
    jump = np.abs(np.diff(r["theta_dot"]))
    near = np.abs(r.t[1:] - t_event) < 1.0
    assert jump[near].max() < 3.0 * jump[~near].max()
    assert np.all(np.isfinite(r["slosh_RP1_1"]))


def test_cli_bundled_expendable_scenario(tmp_path, capsys):
    """The bundled expendable scenario flies the whole ascent (0-140 s) with the tuned
    controller: writes report.md, time_history.parquet (column time plus the signals) and
    simulation.png; it exits 1, as its report says (the illustrative headwind and gust exceed
    the q-alpha limit)."""
    import pyarrow.parquet as pq
    out = tmp_path / "sim"
    status = main(["simulate", "expendable", "expendable_gust_scenario", "--out", str(out),
                   "--quiet", "--csv"])
    assert status == 1
    table = pq.read_table(out / "time_history.parquet")
    cols = table.column_names
    for c in ("time", "alpha", "q_alpha", "delta_tvc", "delta_tvc_cmd", "delta_tvc_rate",
              "v_wind", "dynamic_pressure", "mach", "theta", "slosh_LOX_1", "bend_1"):
        assert c in cols
    t = table.column("time").to_numpy()
    assert t[0] == 0.0 and t[-1] == pytest.approx(140.0)
    text = (out / "report.md").read_text()
    assert "| q_alpha |" in text and "**no**" in text
    assert (out / "simulation.png").stat().st_size > 10_000
    assert (out / "time_history.csv").read_text().startswith("time [s],")


def test_cli_bad_scenario_exits_2(tmp_path, capsys):
    """A scenario with an unknown key: exit 2, one line naming the file and the field."""
    p = tmp_path / "bad.toml"
    p.write_text("[time]\nend = 2.0\n[wind]\nsteady = 1.0\ngust = 3\n")
    assert main(["simulate", "expendable", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "wind.gust" in err


def _demonstrator_scenario(tmp_path, end=None):
    from gnc_slosh.description.bundled import bundled_path
    src = bundled_path("demonstrator_gust_scenario", "scenario")
    text = src.read_text()
    if end is not None:
        text = text.replace("end = 110.0", f"end = {end}")
    p = tmp_path / "demo.toml"
    p.write_text(text.replace('profile = "data/', f'profile = "{src.parent}/data/'))
    return p


def test_cli_demonstrator_scenario_short(tmp_path):
    """The bundled demonstrator scenario (H-infinity controller at 500 Hz) over its first
    5 s: writes the three files and meets every requirement (exit 0)."""
    out = tmp_path / "sim"
    assert main(["simulate", "demonstrator", str(_demonstrator_scenario(tmp_path, 5.0)),
                 "--out", str(out), "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} == {"report.md", "time_history.parquet",
                                               "simulation.png"}


@pytest.mark.slow
def test_cli_demonstrator_scenario_whole_ascent(tmp_path):
    """The bundled demonstrator scenario over the whole ascent its controller covers
    (0-110 s, with the max-q gust): every requirement met (exit 0)."""
    out = tmp_path / "sim"
    assert main(["simulate", "demonstrator", "demonstrator_gust_scenario", "--out", str(out),
                 "--quiet"]) == 0
    assert "all requirements met" in (out / "report.md").read_text()


def test_hinf_controller_at_100hz_loses_stability():
    """The demonstrator H-infinity design (continuous; verified stable by gnc-slosh margins
    at every time) is not implementable at 100 Hz: frozen at 60 s, a 1e-3 rad attitude error
    grows beyond 0.01 rad within 20 s, while at 500 Hz it decays below 1e-4 rad (the reason
    the bundled scenario runs at 500 Hz)."""
    v = load_vehicle("vehicles/demonstrator.toml")
    peaks = {}
    for rate in (100.0, 500.0):
        r = simulate(v, {"time": {"start": 0.0, "end": 20.0, "freeze_at": 60.0},
                         "controller": "demonstrator_hinf_controller",
                         "initial": {"theta": 1e-3}, "flight_computer": {"rate_hz": rate},
                         "actuator": {"max_rate": 10.0}})
        peaks[rate] = np.max(np.abs(r["theta"][-int(rate):]))
    assert peaks[100.0] > 0.01
    assert peaks[500.0] < 1e-4
