"""Issue 28 item 3: robust to the bending mode.

* the bundled expendable dispersions disperse the bending frequency (+-15 %), its damping and
  the mode slope at the IMU, and a dispersed sample's bending frequency really moves in the
  pitch-plane model (checked against the vehicle rebuilt with scaled ``[[bending]]`` tables,
  an independent path: description -> properties instead of the perturbation of the
  properties arrays);
* ``[design] bending_frequency_scales``: validation, the scaled design models of the point
  designer, the grid verification of the scaled vehicles and the worst case in the tune
  report and its JSON;
* the delay margin as a design constraint of :mod:`gnc_slosh.synthesis.loopshape`: its
  (sub)gradient against central differences, and a phase-1 design that reaches the delay
  margin where the same design without the requirement does not, the delay margin measured
  by the margins engine on a loop built by :func:`control.interconnect` (Newton-refined
  crossings, independent of the constraint's frequency grid).
"""

import json

import control
import numpy as np
import pytest

from gnc_slosh import conventions as cv
from gnc_slosh.analysis.loop import loop_transfer
from gnc_slosh.analysis.margins import loop_margins
from gnc_slosh.description import Servo, load_vehicle
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.controller import load_controller
from gnc_slosh.description.requirements import load_requirements, requirements_from_dict
from gnc_slosh.dispersions import dispersions_from_dict, load_dispersions
from gnc_slosh.dispersions.evaluate import make_context
from gnc_slosh.errors import InputError
from gnc_slosh.models.stack import pitch_plane_models
from gnc_slosh.properties import frozen_time_properties
from gnc_slosh.synthesis.feasibility import minimise_violation
from gnc_slosh.synthesis.loopshape import LoopConstraints, NicholsRegion
from gnc_slosh.synthesis.schedule import (attitude_block, attitude_design_plant, initial_pd,
                                          scheduled_controller)
from gnc_slosh.tuning.dispersed import sample_model
from gnc_slosh.tuning.robust import scaled_vehicle, verify_bending

SERVO = Servo(40.0, 0.7, delay=0.02)


@pytest.fixture(scope="module")
def expendable():
    return load_vehicle(bundled_path("expendable", "vehicle"))


def _bending_poles(model, lo=10.0, hi=60.0):
    """The lightly damped poles (zeta < 0.05) of a model with |lambda| in [lo, hi] rad/s."""
    lam = np.linalg.eigvals(np.asarray(model.A, float))
    lam = lam[(lam.imag > 0) & (np.abs(lam) > lo) & (np.abs(lam) < hi)]
    return lam[-lam.real / np.abs(lam) < 0.05]


# ------------------------------------------------------------------ the dispersion file
def test_bundled_expendable_dispersions_disperse_the_bending_mode():
    spec = load_dispersions(bundled_path("expendable_dispersions", "dispersions"))
    p = {q.target: q for q in spec.parameters}
    om = p["bending.*.omega"]
    assert (om.distribution, om.lo, om.hi) == ("uniform", 0.85, 1.15)
    assert {"bending.*.damping_ratio", "bending.*.sigma_imu"} <= set(p)
    for key in ("bending.*.omega", "bending.*.damping_ratio", "bending.*.sigma_imu"):
        assert "engineering estimate" in p[key].justification   # never a claimed citation


def test_dispersed_sample_moves_the_bending_mode_of_the_model(expendable):
    """Scale 1.15 on the frequency and 2 on the damping: the model of the dispersed sample
    equals the model of the vehicle rebuilt with its [[bending]] tables scaled (to 1e-9), and
    its bending pole sits at 1.15 times the nominal one's frequency (to 1 %, the coupling
    with the rigid body and slosh moves it a little) with twice its damping ratio (10 %)."""
    spec = dispersions_from_dict({"name": "t", "provenance": {"source": "test"}, "parameters": [
        {"target": "bending.*.omega", "distribution": "uniform", "lo": 0.8, "hi": 1.2,
         "justification": "test"},
        {"target": "bending.*.damping_ratio", "distribution": "uniform", "lo": 0.5, "hi": 2.0,
         "justification": "test"}]}, "test.toml")
    ctrl = load_controller(bundled_path("expendable_controller", "controller"))
    ctx = make_context(expendable, ctrl, spec, [10.0])
    got = sample_model(ctx, np.array([1.15, 2.0]), 0)
    import dataclasses
    rebuilt = scaled_vehicle(expendable, 1.15)
    rebuilt = dataclasses.replace(rebuilt, bending=tuple(
        dataclasses.replace(b, damping_ratio=2.0 * np.asarray(b.damping_ratio))
        for b in rebuilt.bending))
    ref = pitch_plane_models(frozen_time_properties(rebuilt, [10.0])).at(0)
    np.testing.assert_allclose(np.asarray(got.A), np.asarray(ref.A), rtol=1e-9, atol=1e-9)
    nominal = pitch_plane_models(frozen_time_properties(expendable, [10.0])).at(0)
    p0, p1 = _bending_poles(nominal), _bending_poles(got)
    assert p0.size == 1 and p1.size == 1
    assert abs(p1[0]) / abs(p0[0]) == pytest.approx(1.15, rel=1e-2)
    z0, z1 = -p0[0].real / abs(p0[0]), -p1[0].real / abs(p1[0])
    assert z1 / z0 == pytest.approx(2.0, rel=0.1)


# ------------------------------------------------------------------ the requirements key
_REQ = {"hardware": {"actuator_omega": 70.0}}


def test_bending_frequency_scales_are_read():
    r = requirements_from_dict({**_REQ, "design": {"bending_frequency_scales": [0.85, 1.15]}},
                               "r.toml")
    assert r.design.bending_frequency_scales == (0.85, 1.15)
    assert requirements_from_dict(_REQ, "r.toml").design.bending_frequency_scales == ()


@pytest.mark.parametrize("value, field", [
    (1.15, "design.bending_frequency_scales"),
    ("0.85", "design.bending_frequency_scales"),
    ([0.85, 0.0], "design.bending_frequency_scales[1]"),
    ([0.85, 3.0], "design.bending_frequency_scales[1]"),
    ([0.9, 0.95, 1.05, 1.1, 1.15], "design.bending_frequency_scales"),
])
def test_bad_bending_frequency_scales_name_file_field_and_value(value, field):
    with pytest.raises(InputError) as e:
        requirements_from_dict({**_REQ, "design": {"bending_frequency_scales": value}},
                               "r.toml")
    msg = str(e.value)
    assert "r.toml" in msg and field in msg, msg


def test_scales_on_a_vehicle_without_bending_modes_name_the_requirements_file():
    from gnc_slosh.tuning.designer import PointDesigner
    demo = load_vehicle(bundled_path("demonstrator", "vehicle"))
    r = requirements_from_dict({**_REQ, "design": {"bending_frequency_scales": [0.9]}},
                               "r.toml")
    with pytest.raises(InputError) as e:
        PointDesigner(demo, r)
    assert "r.toml" in str(e.value) and "bending_frequency_scales" in str(e.value)


def test_bundled_expendable_requirements_design_over_the_bending_range(expendable):
    r = load_requirements(bundled_path("expendable_requirements", "requirements"))
    assert r.design.bending_frequency_scales == (0.85, 1.15)
    assert r.margins.delay_margin > 0
    lowest = min(float(np.min(b.omega)) for b in expendable.bending)
    # the gain-stabilised band starts at or below 0.85 x the lowest bending frequency
    assert min(b.omega_min for b in r.gain_bands) <= 0.85 * lowest + 1e-9


def test_bundled_expendable_corners_are_corners_of_the_bending_dispersion_box():
    """The ``[design] corners`` of the bundled ``expendable_requirements`` span the
    bending-frequency range of ``expendable_bending_dispersions`` (both ends included), each
    with the mode least damped and most strongly coupled (the box's lower damping bound, the
    upper bounds of the gimbal deflection and the IMU slope), and the tune starts from the
    nominal stage's bundled result."""
    r = load_requirements(bundled_path("expendable_requirements", "requirements"))
    spec = load_dispersions(bundled_path("expendable_bending_dispersions", "dispersions"))
    box = {q.target.split(".")[-1]: q for q in spec.parameters}
    assert set(box) == {"omega", "damping_ratio", "phi_tvc", "sigma_imu"}
    scales = [c["scale"] for c in r.design.corners]
    assert {box["omega"].lo, box["omega"].hi} <= set(scales)
    for c in r.design.corners:
        assert box["omega"].lo <= c["scale"] <= box["omega"].hi
        assert dict(c) == {"scale": c["scale"], "damping_ratio": box["damping_ratio"].lo,
                           "phi_tvc": box["phi_tvc"].hi, "sigma_imu": box["sigma_imu"].hi}
    assert r.design.start == bundled_path("expendable_nominal_tuned_controller", "controller")
    nominal = load_requirements(bundled_path("expendable_nominal_requirements", "requirements"))
    assert nominal.design.start is None and not nominal.design.corners
    assert (nominal.margins, nominal.gain_bands) == (r.margins, r.gain_bands)


# ------------------------------------------------------------------ design models
def test_point_designer_adds_the_scaled_design_models(expendable):
    """The designer's scaled vehicles give design models whose bending pole is the scale
    times the nominal one (1 %), at the same times."""
    from gnc_slosh.tuning.designer import PointDesigner
    r = requirements_from_dict({**_REQ, "design": {"bending_frequency_scales": [0.85, 1.15]},
                                "gain_stabilisation": [{"omega_min": 12.0, "omega_max": 300.0,
                                                        "max_gain_db": -3.0}]}, "r.toml")
    d = PointDesigner(expendable, r)
    assert len(d.scaled) == 2
    nominal = _bending_poles(d.models([10.0])[0])
    for s, v in zip((0.85, 1.15), d.scaled):
        got = _bending_poles(d.models([10.0], v)[0])
        assert abs(got[0]) / abs(nominal[0]) == pytest.approx(s, rel=1e-2)


# ------------------------------------------------------------------ the delay margin
def _rigid_plant(mu_a=4.0, mu_c=2.0):
    """theta'' = mu_a theta + mu_c delta (aerodynamically unstable rigid body, 2 rad/s)."""
    C = np.vstack([np.eye(2), np.zeros((2, 2))])
    return control.ss([[0, 1], [mu_a, 0]], [[0], [mu_c]], C, np.zeros((4, 1)),
                      inputs=[cv.DELTA_TVC],
                      outputs=[cv.THETA_IMU, cv.THETA_DOT_IMU, cv.Z, cv.Z_DOT],
                      states=[cv.THETA, cv.THETA_DOT], name="rigid")


def _margins(P, theta):
    c = scheduled_controller([0.0, 1.0], [theta, theta], servo=SERVO)
    L = loop_transfer(P, c, 0.0)
    return loop_margins(L.L, delay=L.delay)


def test_delay_margin_constraint_gradient_matches_finite_differences():
    """Gradient of every violation (delay-margin region active on the lag side) vs central
    differences along a random direction (h = 1e-6), away from the kinks of min/max/|.|
    (entries whose one-sided differences agree to 1e-5)."""
    P = _rigid_plant()
    lc = LoopConstraints([P], attitude_block(1), servo=SERVO,
                         region=NicholsRegion(delay_margin=0.3))
    th = np.array([-4.0, -1.4, np.log(60), np.log(0.7), np.log(30), np.log(0.7)])
    v, dv = lc.violations(th, derivative=True)
    pm = np.radians(30.0)
    assert np.any(lc._lag_half_width(pm) > pm)   # the delay part widens the region
    rng = np.random.default_rng(5)
    d = rng.normal(size=th.size)
    h = 1e-6
    v_p, v_m = lc.violations(th + h * d)[0], lc.violations(th - h * d)[0]
    fd = (v_p - v_m) / (2 * h)
    smooth = np.abs((v_p - v) - (v - v_m)) < 1e-5 * h * 1e3
    assert smooth.sum() > 0.9 * v.size
    np.testing.assert_allclose((d @ dv)[smooth], fd[smooth], rtol=1e-5,
                               atol=1e-6 * np.max(np.abs(fd)))


def test_delay_margin_is_designed_for():
    """The PD start of a 3 rad/s placement: phase 1 with the 6 dB / 30 deg region alone ends
    with a delay margin of about 0.15 s (margins engine on the interconnected loop); with
    ``delay_margin = 0.16`` it ends on the boundary of the delay-margin region (1e-3), and the
    margins engine gives a delay margin >= 0.16 s (and still GM+- 6 dB, PM 30 deg).  (From the 4 and 5 rad/s
    placements phase 1 stalls in a local minimum of the region constraint: a local method.)"""
    P = _rigid_plant()
    th0 = initial_pd(P, omega_n=3.0, sections=0)
    plants = [attitude_design_plant(P, servo=SERVO)]
    out = {}
    for tau in (0.0, 0.16):
        lc = LoopConstraints([P], attitude_block(0), servo=SERVO,
                             region=NicholsRegion(delay_margin=tau))
        r = minimise_violation(lc, plants, [th0])
        assert r.stable and lc.worst(r.theta) <= 1e-3   # (phase 1 ends on the boundary)
        out[tau] = _margins(P, r.theta)
    assert out[0.0].closed_loop_stable and out[0.0].delay_margin < 0.16   # not designed for
    m = out[0.16]
    assert m.closed_loop_stable and m.delay_margin >= 0.16
    assert m.gain_margin_upper_db >= 6.0 and m.gain_margin_lower_db <= -6.0
    assert m.phase_margin_deg >= 30.0


def test_region_outside_implies_the_delay_margin():
    """On a grid of PD gains: outside the delay-margin region (0.14 s) on the design grid
    implies a delay margin >= 0.14 s by the margins engine; both outcomes occur, and some
    gains with a delay margin below 0.14 s are inside it."""
    P = _rigid_plant()
    lc = LoopConstraints([P], attitude_block(0), servo=SERVO,
                         region=NicholsRegion(delay_margin=0.14))
    seen, caught = set(), 0
    for kt in (-4.0, -5.0, -6.0, -7.0, -9.0):
        for kq in (-2.5, -3.0, -3.5):
            th = np.array([kt, kq])
            m = _margins(P, th)
            outside = lc.worst(th) <= 0
            assert not outside or (m.closed_loop_stable and m.delay_margin >= 0.14), (th, m)
            seen.add(outside)
            caught += int(m.delay_margin < 0.14 and not outside)
    assert seen == {True, False} and caught > 0


def test_negative_delay_margin_region_is_refused():
    with pytest.raises(InputError, match="delay_margin"):
        NicholsRegion(delay_margin=-0.1)


# ------------------------------------------------------------------ worst case and report
def test_worst_case_over_the_bending_frequency_and_its_report(tmp_path):
    """The bundled tuned controller (its notch tracks the nominal bending frequency) on the
    9.75-10.25 s slice.  Scales 0.95 and 0.97 (stable there): the worst phase margin, its
    scale and time equal the extremes of the margins engine run on each scaled vehicle
    directly (``controller_margins``).  The bundled +-15 %: the worst case is a closed-loop
    instability, at a scale and time where ``controller_margins`` finds the loop unstable (the
    fragility of the notch issue 28 names).  The tune report and ``bending_worst_case.json``
    carry the worst case."""
    import dataclasses

    from test_tune_families import SLICE, _slice_files

    from gnc_slosh.analysis.loop import controller_margins
    from gnc_slosh.report.tune import write_tune_report
    from gnc_slosh.tuning import StopReason, TuneResult, verify

    vehicle, req = _slice_files(tmp_path)
    assert req.design.bending_frequency_scales == (0.85, 1.15)
    ctrl = load_controller(bundled_path("expendable_nominal_tuned_controller", "controller"))
    near = dataclasses.replace(req, design=dataclasses.replace(
        req.design, bending_frequency_scales=(0.95, 0.97)))
    worst = verify_bending(vehicle, ctrl, near, SLICE).worst()
    ms = [controller_margins(scaled_vehicle(vehicle, s), ctrl, SLICE) for s in (0.95, 0.97)]
    assert all(m.closed_loop_stable.all() for m in ms)
    pm = [np.asarray(m.phase_margin_deg) for m in ms]
    i = int(np.argmin([np.min(p) for p in pm]))
    assert worst["phase_margin"]["value"] == pytest.approx(float(np.min(pm[i])), abs=1e-9)
    assert worst["phase_margin"]["scale"] == (0.95, 0.97)[i]
    assert worst["phase_margin"]["time"] == float(SLICE[int(np.argmin(pm[i]))])
    assert worst["phase_margin"]["deficit"] == pytest.approx(30.0 - np.min(pm[i]), abs=1e-9)

    bw = verify_bending(vehicle, ctrl, req, SLICE)
    w = bw.worst()["stability"]
    assert not bw.ok and w["deficit"] == np.inf
    m = controller_margins(scaled_vehicle(vehicle, w["scale"]), ctrl, [w["time"]])
    assert not m.closed_loop_stable[0]
    band = [v.band_gain_db["bending_1_and_above"] for v in bw.verifications]
    assert np.max(np.abs(band[0] - band[1])) > 0.1   # the scales are different vehicles

    res = TuneResult(controller=ctrl, verification=verify(vehicle, ctrl, req, SLICE,
                                                          continuous=False),
                     points=(), history=(), ok=False, stop=StopReason.FIXED_TIMES,
                     stop_reason="test", elapsed_s=0.0, bending=bw)
    write_tune_report(res, vehicle, req, tmp_path / "out")
    data = json.loads((tmp_path / "out" / "bending_worst_case.json").read_text())
    assert data["scales"] == [0.85, 1.15] and data["ok"] is False
    assert data["vehicles"] == ["x0.85", "x1.15"]
    assert data["worst"]["stability"] == {"deficit": None, "scale": w["scale"],
                                          "vehicle": f"x{w['scale']:g}", "time": w["time"]}
    assert "delay_margin" in data["worst"] and "gain_band:bending_1_and_above" in data["worst"]
    md = (tmp_path / "out" / "report.md").read_text()
    assert "## Worst case over the bending frequency" in md
    assert "| stability | unstable | closed loop unstable | x0.85 |" in md
    assert "NOT over the bending-frequency scales" in md


# ------------------------------------------------------------------ the robust design
def _slice_designer(tmp_path, scales):
    import dataclasses

    from test_tune_families import _slice_files

    from gnc_slosh.tuning.designer import PointDesigner
    vehicle, req = _slice_files(tmp_path)
    req = dataclasses.replace(req, design=dataclasses.replace(
        req.design, bending_frequency_scales=scales))
    return vehicle, req, PointDesigner(vehicle, req)


def test_robust_design_models_see_the_fragile_notch(tmp_path):
    """The issue-28 design at 10.0 s (a deep notch at the nominal bending frequency): the loop
    constraints of the nominal design models at 9.75, 10.0 and 10.25 s hold, those with the
    scaled models added are violated, and the margins engine agrees: the nominal vehicle meets
    the -3 dB band and 30 deg, each scaled vehicle breaks the band by more than 10 dB (the
    bending peak slides out of the notch) and at 0.85 the phase margin is below 10 deg."""
    from test_tune_families import _bundled_designs

    from gnc_slosh.analysis.loop import controller_margins
    from gnc_slosh.analysis.continuous import band_peaks_db
    from gnc_slosh.tuning.designer import schedule_controller
    vehicle, req, des = _slice_designer(tmp_path, (0.85, 1.15))
    _, designs = _bundled_designs(req)
    theta = designs[10.0][0]
    times = [9.75, 10.0, 10.25]
    kw = dict(servo=req.hardware, region=des.region, gain_bands=tuple(des.bands))
    nominal = des.models(times)
    scaled = [m for v in des.scaled for m in des.models(times, v)]
    assert LoopConstraints(nominal, des.block, **kw).worst(theta) <= 0
    assert LoopConstraints(nominal + scaled, des.block, **kw).worst(theta) > 1.0
    ctrl = schedule_controller(req, {9.75: designs[10.0], 10.25: designs[10.0]})
    m = [controller_margins(v, ctrl, times) for v in [vehicle] + des.scaled]
    band = [band_peaks_db(x, [(14.0, 300.0)])[0] for x in m]
    assert np.all(band[0] <= -3.0) and np.all(m[0].phase_margin_deg >= 30.0)
    assert np.all(band[1] > 7.0) and np.all(band[2] > 7.0)
    assert np.all(m[1].phase_margin_deg < 10.0)


@pytest.mark.slow
def test_robust_design_holds_over_the_whole_bending_range(tmp_path):
    """One cold design point at 10.0 s (neighbours 9.75 and 10.25 s), with and without the
    scaled models (0.85, 1.15): by the margins engine on the vehicle scaled by 0.85 to 1.15 in
    steps of 0.05 (intermediate scales never designed for), the nominal design is unstable or
    breaks the -3 dB band somewhere, the robust one is stable with the 6 dB / 30 deg margins,
    the band limit and the delay margin at every scale.  (About 2-3 min on 2 cores: slow; the
    fast test of the same constraints is ``test_robust_design_models_see_the_fragile_notch``.)"""
    from gnc_slosh.analysis.continuous import band_peaks_db
    from gnc_slosh.analysis.loop import controller_margins
    from gnc_slosh.tuning.designer import schedule_controller
    held = {}
    for scales in ((), (0.85, 1.15)):
        vehicle, req, des = _slice_designer(tmp_path, scales)
        th = des.design(10.0, [9.75, 10.25], None)
        ctrl = schedule_controller(req, {9.75: th, 10.25: th})
        ok = []
        for s in np.arange(0.85, 1.1501, 0.05):
            m = controller_margins(scaled_vehicle(vehicle, float(s)), ctrl, [9.75, 10.0, 10.25])
            band = band_peaks_db(m, [(14.0, 300.0)])[0]
            ok.append(bool(m.closed_loop_stable.all() and np.all(band <= -3.0)
                           and np.all(m.gain_margin_upper_db >= 6.0)
                           and np.all(m.gain_margin_lower_db <= -6.0)
                           and np.all(m.phase_margin_deg >= 30.0)
                           and np.all(m.delay_margin >= req.margins.delay_margin)))
        held[scales] = ok
    assert not all(held[()])
    assert all(held[(0.85, 1.15)])


def test_tune_verifies_the_scaled_vehicles_and_is_not_ok_when_they_fail(tmp_path, monkeypatch):
    """The engine with fixed design times and a stand-in designer returning the issue-28
    design at 10.0 s everywhere (one family, so the nominal slice verifies continuously): the
    scaled vehicles are verified on the grid, fail, and the result is not ok; its stop reason,
    report verdict and command line say so."""
    from test_tune_families import _bundled_designs

    from gnc_slosh.report.tune import write_tune_report
    from gnc_slosh.tuning import engine
    from gnc_slosh.tuning.designer import PointDesigner
    vehicle, req, _ = _slice_designer(tmp_path, (0.85, 1.15))
    _, designs = _bundled_designs(req)
    monkeypatch.setattr(PointDesigner, "design",
                        lambda self, t, nb, warm, extra=(), deadline=None: designs[10.0])
    said = []
    res = engine.tune(vehicle, req, progress=said.append)
    assert res.verification.ok.all() and res.verification.continuous is not None
    assert any("bending-frequency scales [0.85, 1.15]" in s for s in said)
    assert res.bending is not None and not res.bending.ok and not res.ok
    assert res.stop is engine.StopReason.FIXED_TIMES
    assert "bending-frequency scales [0.85, 1.15] fail on the grid" in res.stop_reason
    write_tune_report(res, vehicle, req, tmp_path / "out")
    md = (tmp_path / "out" / "report.md").read_text()
    assert "NOT over the bending-frequency scales" in md


def test_bending_corner_scales_the_other_bending_fields(tmp_path):
    """``[design] bending_corner``: every scaled vehicle's bending tables have those fields
    scaled too (checked against the vehicle description itself), a scale of 1 is allowed with
    a corner only, and bad corners are refused naming the field."""
    import dataclasses

    from gnc_slosh.description.requirements import DesignOptions
    from gnc_slosh.tuning.robust import scaled_vehicles
    vehicle = load_vehicle(bundled_path("expendable", "vehicle"))
    req = load_requirements(bundled_path("expendable_nominal_requirements", "requirements"))
    corner = {"damping_ratio": 0.5, "phi_tvc": 1.2, "sigma_imu": 1.2}
    req = dataclasses.replace(req, design=dataclasses.replace(
        req.design, bending_frequency_scales=(0.85, 1.0, 1.15), bending_corner=corner))
    b0 = vehicle.bending[0]
    for s, v in scaled_vehicles(vehicle, req):
        b = v.bending[0]
        assert np.allclose(b.omega, s * np.asarray(b0.omega), rtol=1e-15)
        assert np.allclose(b.damping_ratio, 0.5 * np.asarray(b0.damping_ratio), rtol=1e-15)
        assert np.allclose(b.phi_tvc, 1.2 * np.asarray(b0.phi_tvc), rtol=1e-15)
        assert np.allclose(b.sigma_imu, 1.2 * np.asarray(b0.sigma_imu), rtol=1e-15)
        assert np.array_equal(b.phi_imu, b0.phi_imu)
        assert np.array_equal(b.generalized_mass, b0.generalized_mass)
    with pytest.raises(InputError, match="1 only with a bending_corner"):
        DesignOptions(bending_frequency_scales=(1.0, 1.15))
    with pytest.raises(InputError, match="bending_corner.omega"):
        DesignOptions(bending_frequency_scales=(1.15,), bending_corner={"omega": 2.0})
    with pytest.raises(InputError, match="bending_corner.phi_tvc"):
        DesignOptions(bending_frequency_scales=(1.15,), bending_corner={"phi_tvc": -1.0})
    with pytest.raises(InputError, match="give the scales too"):
        DesignOptions(bending_corner={"phi_tvc": 1.2})
