"""``gnc-slosh tune`` (issue 15): requirements file, hard loop constraints in the structured
synthesis, the design/verify iteration and the bundled tuned controllers.

Independent checks: the Nichols-region constraint is evaluated on the synthesis side
(:mod:`gnc_slosh.synthesis.loopshape`, frequency response of the block on a fixed grid) and
checked with the margins engine on a loop built by :func:`control.interconnect`
(:func:`gnc_slosh.analysis.loop.loop_transfer`, Newton-refined crossings); the tune verdict is
checked against ``gnc-slosh margins`` run on the controller file it writes.
"""

from pathlib import Path

import numpy as np
import pytest

import control

from gnc_slosh import conventions as cv
from gnc_slosh.analysis.loop import loop_transfer
from gnc_slosh.analysis.margins import loop_margins
from gnc_slosh.cli import main
from gnc_slosh.description import Servo
from gnc_slosh.description.controller import load_controller
from gnc_slosh.description.requirements import load_requirements
from gnc_slosh.errors import InputError
from gnc_slosh.synthesis.loopshape import LoopConstraints, NicholsRegion
from gnc_slosh.synthesis.schedule import attitude_block, design_point, scheduled_controller
from gnc_slosh.synthesis.weights import complementary_weight

SERVO = Servo(40.0, 0.7, delay=0.02)


def _rigid_plant(mu_a=4.0, mu_c=2.0):
    """theta'' = mu_a theta + mu_c delta (aerodynamically unstable rigid body, pole at 2 rad/s)."""
    C = np.vstack([np.eye(2), np.zeros((2, 2))])
    return control.ss([[0, 1], [mu_a, 0]], [[0], [mu_c]], C, np.zeros((4, 1)),
                      inputs=[cv.DELTA_TVC], outputs=[cv.THETA_IMU, cv.THETA_DOT_IMU, cv.Z, cv.Z_DOT],
                      states=[cv.THETA, cv.THETA_DOT], name="rigid")


def _margins(P, theta):
    c = scheduled_controller([0.0, 1.0], [theta, theta], servo=SERVO)
    L = loop_transfer(P, c, 0.0)
    return loop_margins(L.L, delay=L.delay)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_hard_nichols_constraint_keeps_the_design_out_of_the_region():
    """A weak soft disk-margin weight (alpha 0.3) with a low-bandwidth T weight lets the PD
    design into the 6 dB / 30 deg region (lower gain margin about -4.8 dB); the same design
    with the hard region constraint (designed for 6.5 dB / 32 deg) stays out: the margins
    engine on the interconnected loop gives GM+ >= 6 dB, GM- <= -6 dB and PM >= 30 deg."""
    P = _rigid_plant()
    th0 = np.array([-4.0, -1.4])
    kw = dict(servo=SERVO, disk_alpha=0.3, starts=1, max_iter=100, sections=0,
              W_T=complementary_weight(2.0, peak=1.2, high_freq=0.2))
    soft = design_point([P], th0, **kw)
    lc = LoopConstraints([P], attitude_block(0), servo=SERVO,
                         region=NicholsRegion(6.5, 6.5, 32.0), weight=10.0)
    hard = design_point([P], soft.theta, penalty=lc, **kw)
    ms, mh = _margins(P, soft.theta), _margins(P, hard.theta)
    assert ms.closed_loop_stable and mh.closed_loop_stable
    assert ms.gain_margin_lower_db > -6.0 or ms.phase_margin_deg < 30.0   # soft: inside
    assert lc.worst(soft.theta) > 0.05
    assert lc.worst(hard.theta) <= 1e-9
    assert mh.gain_margin_upper_db >= 6.0 and mh.gain_margin_lower_db <= -6.0
    assert mh.phase_margin_deg >= 30.0
    assert hard.gamma > soft.gamma   # the constraint costs objective: it was active


def test_loop_constraint_gradient_matches_finite_differences():
    """Analytic gradient of every violation vs central differences (h = 1e-6, rtol 1e-6),
    on a block with two sections (controller states) and a gain band."""
    P = _rigid_plant()
    blk = attitude_block(2)
    lc = LoopConstraints([P], blk, servo=SERVO, gain_bands=[(15.0, 34.0, -6.0)],
                         crossover=(0.5, 8.0))
    rng = np.random.default_rng(3)
    th = np.array([-4.0, -1.4, np.log(60), np.log(0.7), np.log(30), np.log(0.7),
                   np.log(90), np.log(0.5), np.log(45), np.log(0.9)])
    v, dv = lc.violations(th, derivative=True)
    d = rng.normal(size=th.size)
    h = 1e-6
    fd = (lc.violations(th + h * d)[0] - lc.violations(th - h * d)[0]) / (2 * h)
    np.testing.assert_allclose(d @ dv, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))


def test_outside_the_region_implies_the_margins():
    """On a grid of PD gains: outside the region on the design grid implies GM+ >= 6 dB,
    GM- <= -6 dB and PM >= 30 deg by the margins engine (the region is the stronger
    condition); both outcomes occur."""
    P = _rigid_plant()
    lc = LoopConstraints([P], attitude_block(0), servo=SERVO)
    seen = set()
    for kt in (-2.3, -3.0, -4.0, -6.0, -9.0):
        for kq in (-0.3, -1.0, -2.0, -3.0):
            th = np.array([kt, kq])
            m = _margins(P, th)
            met = bool(m.closed_loop_stable and m.gain_margin_upper_db >= 6 and
                       m.gain_margin_lower_db <= -6 and m.phase_margin_deg >= 30)
            outside = lc.worst(th) <= 0
            assert met or not outside, (th, m)
            seen.add(outside)
    assert seen == {True, False}


REQ = """
name = "small"
[margins]
gain_margin_upper_db = {gm}
gain_margin_lower_db = {gm}
phase_margin_deg = {pm}
[structure]
sections = 0
[hardware]
actuator_omega = 40.0
actuator_damping_ratio = 0.7
delay = 0.02
[design]
times = {times}
initial_points = 2
max_points = 3
starts = 1
max_iter = 40
time_limit = 60.0
"""


TINY = """
name = "tiny rigid vehicle"
default_trajectory = "tiny_trajectory.csv"
[provenance]
source = "test fixture: a rigid body with a gimballed engine, no propellant, no aero"
[structure]
mass = 10000.0
station_cg = 10.0
inertia = 2.0e5
[engine]
gimbal_station = 0.0
max_deflection = 0.1
[imu]
station = 15.0
"""
TINY_TRAJECTORY = """# test fixture
time [s],thrust [N],axial_accel [m/s^2],dynamic_pressure [Pa],mach [-],airspeed [m/s],altitude [m]
0.0,2.0e5,10.0,0.0,0.0,0.0,0.0
10.0,2.5e5,15.0,0.0,0.0,100.0,1000.0
20.0,3.0e5,20.0,0.0,0.0,200.0,3000.0
"""


def _req(tmp_path, gm=6.0, pm=30.0, times='"auto"'):
    """The small problem: a rigid vehicle (double integrator, 3 trajectory times), a PD."""
    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "tiny_trajectory.csv").write_text(TINY_TRAJECTORY)
    p = tmp_path / "req.toml"
    p.write_text(REQ.format(gm=gm, pm=pm, times=times))
    return p


@pytest.mark.parametrize("text, field, value", [
    ("[margins]\nphase_margin_deg = 95.0\n", "margins.phase_margin_deg", "95.0"),
    ("[design]\ntimes = 'sometimes'\n", "design.times", "sometimes"),
    ("[[gain_stabilisation]]\nomega_min = 20.0\nomega_max = 10.0\nmax_gain_db = -6\n",
     "gain_stabilisation[0].omega_max", "10.0"),
    ("[structure]\nsection = 2\n", "structure.section", "sections"),
    ("[design]\nverify_step = -0.5\n", "design.verify_step", "-0.5"),
])
def test_requirements_errors_name_file_field_value(tmp_path, text, field, value):
    p = tmp_path / "bad_req.toml"
    p.write_text("[hardware]\nactuator_omega = 40.0\n" + text)
    with pytest.raises(InputError) as e:
        load_requirements(p)
    msg = str(e.value)
    assert "bad_req.toml" in msg and field in msg and value in msg, msg


def test_requirements_need_hardware(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text("[margins]\nphase_margin_deg = 30.0\n")
    with pytest.raises(InputError, match="hardware"):
        load_requirements(p)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_tune_small_problem_agrees_with_margins(tmp_path, capsys):
    """A PD tuned on a rigid vehicle at two fixed design times: verified (exit 0), and
    ``gnc-slosh margins`` agrees on the controller file it wrote."""
    out = tmp_path / "tune"
    req = _req(tmp_path, times="[0.0, 20.0]")
    code = main(["tune", str(tmp_path / "tiny.toml"), "--requirements", str(req),
                 "--out", str(out), "--quiet"])
    assert code == 0
    line = capsys.readouterr().out
    assert ("verified" in line) if code == 0 else ("NOT verified" in line and "binding" in line)
    text = (out / "report.md").read_text()
    assert "Binding requirement" in text and "Design points" in text
    ctrl = load_controller(out / "controller.toml")
    assert ctrl.gains.time.tolist() == [0.0, 20.0]
    # the provenance names the tune run, not the generic schedule writer
    assert ctrl.provenance["source"].startswith("gnc-slosh tune with ")
    assert "at 2 design points" in ctrl.provenance["source"]
    assert main(["margins", str(tmp_path / "tiny.toml"), "--controller", str(out / "controller.toml"),
                 "--out", str(tmp_path / "m"), "--quiet"]) == code


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_infeasible_requirements_end_in_bounded_time_with_exit_1(tmp_path, capsys):
    """20 dB / 80 deg with every gain crossover in 5-10 rad/s: infeasible by physics (the
    20 ms delay and the 40 rad/s, 0.7 servo alone lag 5.7 + 10 deg at 5 rad/s, so a PD on the
    rigid vehicle gets at most 74 deg there; a faster phase 1 met 20 dB / 80 deg with a slow
    crossover, which the test assumed impossible).  Exit 1 once the time limit is reached
    (the two initial designs run), the best design written with its binding requirement."""
    out = tmp_path / "tune"
    req = _req(tmp_path, gm=20, pm=80)
    req.write_text(req.read_text() + "[crossover]\nomega_min = 5.0\nomega_max = 10.0\n")
    code = main(["tune", str(tmp_path / "tiny.toml"), "--requirements", str(req),
                 "--out", str(out), "--quiet", "--time-limit", "1"])
    assert code == 1
    line = capsys.readouterr().out
    assert "NOT verified" in line and "binding" in line
    assert load_controller(out / "controller.toml").requirements.phase_margin_deg == 80.0
    assert "short by" in (out / "report.md").read_text()


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("vehicle", [
    "demonstrator",
    "expendable"])
def test_bundled_tune_runs_verify(vehicle, tmp_path):
    """The full bundled tune (2-core machine beside another tune, 2026-12-25: demonstrator
    255 s, expendable, the second stage with its corners, 830 s): exit 0, and ``gnc-slosh
    margins`` verifies it."""
    out = tmp_path / "tune"
    assert main(["tune", vehicle, "--requirements", f"{vehicle}_requirements",
                 "--out", str(out), "--quiet"]) == 0
    assert main(["margins", vehicle, "--controller", str(out / "controller.toml"),
                 "--out", str(tmp_path / "m"), "--quiet"]) == 0


DISP = """
name = "tiny dispersions"
[provenance]
source = "test fixture"
[sampling]
method = "lhs"
samples = 12
seed = 3
[verification]
probability = 0.9
confidence = 0.5
[[parameters]]
target = "structure.inertia"
distribution = "uniform"
lo = {lo}
hi = {hi}
justification = "test fixture: a wide inertia range, so that the control authority spans {lo}-{hi}x"
"""


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_tune_with_dispersions_verifies_the_samples_like_gnc_slosh_dispersions(tmp_path, capsys):
    """With a [dispersions] table, the samples are verified once the nominal design holds:
    the tune's failing-sample count equals an independent recount from the margins of
    ``run_dispersions`` on the written controller (against the same 6 dB / 30 deg goals, over
    the physical samples), the design kept is the best dispersed round, every dispersed vehicle
    listed as joined belongs to a kept design point, and the exit code follows the
    order-statistics verdict (1 here: it fails)."""
    import re
    from gnc_slosh.description import load_vehicle
    from gnc_slosh.dispersions import load_dispersions, run_dispersions
    req = _req(tmp_path, times="[0.0, 20.0]")
    (tmp_path / "disp.toml").write_text(DISP.format(lo=0.25, hi=4.0))
    req.write_text(req.read_text() + '[dispersions]\nfile = "disp.toml"\ndesign_samples = 2\n'
                   'rounds = 1\n')
    out = tmp_path / "tune"
    code = main(["tune", str(tmp_path / "tiny.toml"), "--requirements", str(req),
                 "--out", str(out), "--quiet"])
    text = (out / "report.md").read_text()
    assert "## Dispersed vehicles" in text
    ctrl = load_controller(out / "controller.toml")
    res = run_dispersions(load_vehicle(tmp_path / "tiny.toml"), ctrl,
                          load_dispersions(tmp_path / "disp.toml"), n_workers=0)
    st = res.closed_loop_stable
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = st & (20 * np.log10(res.gain_margin_upper) >= 6.0) \
            & (20 * np.log10(res.gain_margin_lower) <= -6.0) \
            & (np.degrees(res.phase_margin) >= 30.0)
    k = int((~ok.all(axis=1) & res.valid).sum())
    assert f"**{k} samples fail**" in text
    rounds = [int(m) for m in re.findall(r"dispersed: (\d+) of 12 samples fail \|", text)]
    assert len(rounds) == 2 and k == min(rounds)
    for td in re.findall(r"^\| \d+ \| [\d.]+ \| ([\d.]+) \|$", text, re.M):
        assert float(td) in ctrl.gains.time.tolist()
    assert k > 0 and code == 1   # a 16x authority range cannot hold 6 dB everywhere with a PD
    assert "NOT over the dispersed vehicles" in capsys.readouterr().out
    assert "over the dispersed vehicles: NO" in (out / "controller.toml").read_text()


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_tune_with_narrow_dispersions_exits_0(tmp_path):
    """A +-1 % inertia range: every sample keeps the margins, the verdict holds, exit 0."""
    req = _req(tmp_path, times="[0.0, 20.0]")
    (tmp_path / "disp.toml").write_text(DISP.format(lo=0.99, hi=1.01))
    req.write_text(req.read_text() + '[dispersions]\nfile = "disp.toml"\n')
    out = tmp_path / "tune"
    assert main(["tune", str(tmp_path / "tiny.toml"), "--requirements", str(req),
                 "--out", str(out), "--quiet"]) == 0
    assert "**0 samples fail**" in (out / "report.md").read_text()


class _FakeVerification:
    def __init__(self, ok, score):
        self.ok, self._score = np.asarray(ok), np.asarray(score, float)

    def normalised(self):
        return self._score


def test_refinement_adds_the_worst_time_of_each_failing_run():
    """Failing times 1-7 and 9 with design points 0, 5, 10: the runs are {1, 2, 3, 4} (worst
    2), {5, 6, 7} (cut at the design point 5, which is skipped although it scores worst: 6)
    and {9} (cut by the gap); the worst run first, at most ``batch``."""
    from gnc_slosh.tuning.designer import refinement_times as _refinement_times
    traj = np.arange(11.0)
    ok = np.ones(11, bool)
    ok[[1, 2, 3, 4, 5, 6, 7, 9]] = False
    score = np.zeros(11)
    score[[1, 2, 3, 4, 5, 6, 7, 9]] = [1.0, 3.0, 2.0, 0.2, 9.0, 5.0, 1.0, 0.5]
    designs = {0.0: None, 5.0: None, 10.0: None}
    v = _FakeVerification(ok, score)
    assert _refinement_times(traj, v, designs, 10) == [6.0, 2.0, 9.0]
    assert _refinement_times(traj, v, designs, 2) == [6.0, 2.0]
    assert _refinement_times(traj, _FakeVerification(np.ones(11, bool), score), designs, 4) == []


def test_constraint_refinement_finds_what_a_coarse_grid_misses():
    """A 60-point grid (plus the band's 60) misses the peak of the lightly damped bending
    resonance of the expendable loop (PD at t = 70 s); refine() adds the violated local maxima, after which the grid's
    worst violation is within 1 % of that on a 200,000-point log grid (same loop), and a
    second refine() of the same design adds nothing new above the dense maximum."""
    from gnc_slosh.description import load_vehicle
    from gnc_slosh.description.bundled import bundled_path
    from gnc_slosh.models.stack import pitch_plane_models
    from gnc_slosh.properties import frozen_time_properties
    from gnc_slosh.synthesis.schedule import initial_pd
    v = load_vehicle(bundled_path("expendable", "vehicle"))
    m = pitch_plane_models(frozen_time_properties(v, np.array([70.0]))).at(0)
    th = initial_pd(m, omega_n=1.0, sections=0)
    kw = dict(servo=Servo(70.0, 0.7, delay=0.02), gain_bands=((15.0, 300.0, -3.0),))
    coarse = LoopConstraints([m], attitude_block(0), omega=np.geomspace(1e-2, 1e3, 60), **kw)
    dense = LoopConstraints([m], attitude_block(0), omega=np.geomspace(1e-2, 1e3, 200_000),
                            **kw)
    assert np.max(coarse.pointwise(th)) == coarse.worst(th)
    before, truth = coarse.worst(th), dense.worst(th)
    assert before < 0.7 * truth
    assert coarse.refine(th) > 0
    assert coarse.worst(th) == pytest.approx(truth, rel=1e-2)
    coarse.refine(th)
    assert coarse.worst(th) <= truth * (1 + 1e-2)


@pytest.mark.parametrize("table, field", [
    ('[dispersions]\nfile = "nope"\n', "dispersions.file"),
    ('[dispersions]\nfile = "sub/none.toml"\n', "dispersions.file"),
    ('[dispersions]\nfile = "expendable_dispersions"\nrounds = 11\n', "dispersions.rounds"),
    ('[dispersions]\nfile = "expendable_dispersions"\ndesign_samples = -1\n',
     "dispersions.design_samples"),
    ('[dispersions]\nrounds = 1\n', "dispersions.file"),
])
def test_dispersions_table_errors_name_file_and_field(tmp_path, table, field):
    p = tmp_path / "req.toml"
    p.write_text("[hardware]\nactuator_omega = 40.0\n" + table)
    with pytest.raises(InputError) as e:
        load_requirements(p)
    assert "req.toml" in str(e.value) and field in str(e.value), str(e.value)


def test_dispersions_file_resolves_next_to_the_requirements_or_bundled(tmp_path, monkeypatch):
    (tmp_path / "d.toml").write_text(DISP.format(lo=0.9, hi=1.1))
    p = tmp_path / "req.toml"
    p.write_text('[hardware]\nactuator_omega = 40.0\n[dispersions]\nfile = "d.toml"\n')
    monkeypatch.chdir("/")
    assert load_requirements(p).dispersions.path == tmp_path / "d.toml"
    p.write_text('[hardware]\nactuator_omega = 40.0\n[dispersions]\n'
                 'file = "expendable_dispersions"\n')
    assert load_requirements(p).dispersions.path.name == "expendable_dispersions.toml"


def test_bundled_expendable_tuned_controller_meets_its_requirements(tmp_path):
    """``expendable_tuned_controller`` (written by ``gnc-slosh tune expendable --requirements
    expendable_requirements``, see its header) passes ``gnc-slosh margins`` (the continuous
    verification, exit 0) and meets ``expendable_requirements`` at every trajectory time and
    every 0.25 s between (561 times) and between them, the gain-stabilised band included, and
    the tune's verification of the bending-frequency scales holds; at 15 times the band is
    re-checked by python-control's state-space frequency response of the interconnected loop
    on a 20,000-point grid (independent of the margins engine).  The independent check every
    0.01 s is ``tests/test_bundled_verify.py``."""
    from gnc_slosh.description import load_vehicle
    from gnc_slosh.description.bundled import bundled_path
    from gnc_slosh.models.stack import pitch_plane_models
    from gnc_slosh.properties import frozen_time_properties
    from gnc_slosh.tuning.robust import verify_bending
    from gnc_slosh.tuning.verification import verification_times as _verification_times, verify
    assert main(["margins", "expendable", "--controller", "expendable_tuned_controller",
                 "--out", str(tmp_path / "m"), "--quiet"]) == 0
    vehicle = load_vehicle(bundled_path("expendable", "vehicle"))
    ctrl = load_controller(bundled_path("expendable_tuned_controller", "controller"))
    req = load_requirements(bundled_path("expendable_requirements", "requirements"))
    traj = np.asarray(vehicle.trajectory.t, float)
    vt = _verification_times(traj, req.design.verify_step)
    v = verify(vehicle, ctrl, req, vt)
    assert traj.size == 141 and vt.size == 561 and v.ok.all() and v.continuous is not None
    assert verify_bending(vehicle, ctrl, req, vt).ok
    band = req.gain_bands[0]
    times = np.linspace(0.0, 140.0, 15)
    stack = pitch_plane_models(frozen_time_properties(vehicle, times))
    w = np.geomspace(band.omega_min, band.omega_max, 20_000)
    for i, t in enumerate(times):
        L = loop_transfer(stack.at(i), ctrl, t)
        g = np.abs(np.squeeze(control.frequency_response(L.L, w).complex))
        assert 20 * np.log10(g.max()) <= band.max_gain_db + 1e-6, t


def test_verification_times_include_the_trajectory_and_the_step_grid():
    from gnc_slosh.tuning.verification import verification_times as _verification_times
    traj = np.array([0.0, 0.7, 2.0])
    assert np.array_equal(_verification_times(traj, 0.0), traj)
    assert np.allclose(_verification_times(traj, 0.5), [0.0, 0.5, 0.7, 1.0, 1.5, 2.0])
