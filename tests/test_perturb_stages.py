"""The physics stages of perturbed_properties (issue 25 item 4), each against
frozen_time_properties of a vehicle modified with dataclasses.replace (the exact effect of the
same change of the description), or against the closed form where the change is not one of
the description (frequency scale, hinge offset, IMU station); and the failure reasons: all of
them, in the stated order (REASON_ORDER).

Tolerance: 1e-11 relative (the perturbation updates the nominal moments instead of summing
them afresh: a few ulps of the datum moments, amplified by the cancellation S_2 - m x^2)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gnc_slosh import load_vehicle
from gnc_slosh.description.controller import load_controller
from gnc_slosh.description.vehicle import Structure
from gnc_slosh.dispersions import _stages as st
from gnc_slosh.dispersions import dispersions_from_dict
from gnc_slosh.dispersions.evaluate import make_context
from gnc_slosh.dispersions.perturb import REASON_ORDER, perturbed_properties
from gnc_slosh.properties import frozen_time_properties

ROOT = Path(__file__).resolve().parents[1]
VEH = ROOT / "vehicles"
RTOL = 1e-11


def _spec(*targets):
    return dispersions_from_dict({"name": "t", "provenance": {"source": "test"}, "parameters": [
        {"target": t, "distribution": "uniform", "lo": lo, "hi": hi, "justification": "test"}
        for t, lo, hi in targets]}, "test.toml")


def _ctx(name, *targets, n=7):
    v = load_vehicle(VEH / f"{name}.toml")
    c = load_controller(VEH / f"{name}_controller.toml")
    t = np.linspace(*v.trajectory.span, n)
    return v, make_context(v, c, _spec(*targets), t), t


def _close(a, b, names, rtol=RTOL):
    for f in names:
        np.testing.assert_allclose(getattr(a, f)[0], getattr(b, f), rtol=rtol, atol=1e-300,
                                   err_msg=f)


RIGID = ("mass", "x_cg", "inertia", "mass_total", "x_cg_total", "inertia_total")


def test_dry_structure_and_rigid_body_stages_equal_a_rebuilt_vehicle():
    v, ctx, t = _ctx("demonstrator", ("structure.mass", 0.5, 2.0),
                     ("structure.station_cg", -1.0, 1.0), ("structure.inertia", 0.5, 2.0))
    x = np.array([[1.21, 0.37, 0.8]])
    dry, flags = st.dry_structure(ctx.bound, x, v.structure)
    assert not any(m.any() for m, _ in flags)
    pend, _ = st.pendula(ctx.bound, x, ctx.props.slosh)
    rigid, flags = st.rigid_body(ctx.props, v.structure, dry, pend)
    s = v.structure
    ref = frozen_time_properties(replace(v, structure=Structure(
        mass=s.mass * 1.21, station_cg=s.station_cg + 0.37, inertia=s.inertia * 0.8)), t)
    _close(rigid, ref.rigid, RIGID + ("x_tvc",))
    assert not flags[0][0].any()


def test_zero_slosh_mass_scale_equals_the_modes_frozen():
    """Every pendulum's liquid moved into m_B at its rest station is the vehicle whose modes
    are all frozen (min_fill_ratio above every fill: frozen modes join m_B as point masses at
    their rest stations)."""
    v, ctx, t = _ctx("demonstrator", ("tanks.*.slosh_mass", 0.0, 2.0))
    x = np.zeros((1, 1))
    pend, flags = st.pendula(ctx.bound, x, ctx.props.slosh)
    assert not any(m.any() for m, _ in flags)
    dry, _ = st.dry_structure(ctx.bound, x, v.structure)
    rigid, _ = st.rigid_body(ctx.props, v.structure, dry, pend)
    ref = frozen_time_properties(replace(v, min_fill_ratio=100.0), t)
    assert not ref.slosh_active.any() and ctx.props.slosh_active.all()
    _close(rigid, ref.rigid, RIGID)
    np.testing.assert_array_equal(pend.mass, 0.0)


def test_thrust_scale_equals_a_trajectory_with_that_thrust():
    """Gamma' = (s T - D)/m; the cylinder modes follow sqrt(Gamma) (omega^2 = Gamma xi
    tanh(xi h/R)/R) and the smooth-wall damping Gamma^(-1/4), as the rebuilt vehicle."""
    v, ctx, t = _ctx("demonstrator", ("engine.thrust", 0.8, 1.2))
    x = np.array([[1.07]])
    pend, _ = st.pendula(ctx.bound, x, ctx.props.slosh)
    cond, ratio, flags = st.acceleration(ctx.bound, x, ctx.props, ctx.props.mass_total[None])
    slosh, f2 = st.slosh_modes(ctx.bound, x, v, ctx.props.slosh, pend, ratio)
    ref = frozen_time_properties(replace(v, trajectory=replace(
        v.trajectory, thrust=v.trajectory.thrust * 1.07)), t)
    _close(cond, ref.trajectory, ("t", "accel", "thrust", "drag", "velocity", "q_bar", "mach",
                                  "altitude"))
    _close(slosh, ref.slosh, ("omega", "damping_ratio", "length", "x_hinge", "x_mass", "mass",
                              "propellant_mass", "fill_height"))
    assert not np.allclose(slosh.omega[0], ctx.props.slosh_omega, rtol=1e-3)
    assert not flags[0][0].any() and not f2[0][0].any()


def test_dispersed_damping_ratio_equals_a_tank_with_that_ratio():
    v, ctx, t = _ctx("demonstrator", ("tanks.LOX.damping_ratio", 0.0, 0.05))
    x = np.array([[0.013]])
    pend, _ = st.pendula(ctx.bound, x, ctx.props.slosh)
    _, ratio, _ = st.acceleration(ctx.bound, x, ctx.props, ctx.props.mass_total[None])
    slosh, _ = st.slosh_modes(ctx.bound, x, v, ctx.props.slosh, pend, ratio)
    tanks = tuple(replace(tk, damping_ratio=0.013) if tk.name == "LOX" else tk for tk in v.tanks)
    ref = frozen_time_properties(replace(v, tanks=tanks), t)
    np.testing.assert_allclose(slosh.damping_ratio[0], ref.slosh_damping_ratio, rtol=RTOL)


def test_aero_stage_equals_rebuilt_tables():
    v, ctx, t = _ctx("demonstrator", ("aero.cn_alpha", 0.5, 1.5), ("aero.cp_station", -1, 1),
                     ("fins.cn_delta", 0.5, 1.5))
    x = np.array([[1.3, -0.4, 0.85]])
    aero = st.aero_forces(ctx.bound, x, v, ctx.props.aero, ctx.props.x_cg[None])
    a, f = v.aero, v.fins
    ref = frozen_time_properties(replace(
        v, aero=replace(a, cn_alpha=a.cn_alpha * 1.3, cp_station=a.cp_station - 0.4),
        fins=replace(f, cn_delta=f.cn_delta * 0.85)), t)
    _close(aero, ref.aero, ("normal_force_slope", "x_cp", "fin_force_slope", "x_fin"))


def test_bending_stage_equals_rebuilt_modes_and_the_imu_closed_form():
    v, ctx, t = _ctx("expendable", ("bending.1.omega", 0.5, 1.5), ("bending.1.phi_tvc", 0.5, 2),
                     ("bending.1.sigma_imu", 0.5, 2), ("imu.station", -1.0, 1.0))
    x = np.array([[1.1, 0.7, 1.4, 0.0], [1.1, 0.7, 1.4, 0.25]])
    bend, flags = st.bending_modes(ctx.bound, x, ctx.props.bending)
    assert not flags[0][0].any()
    b = v.bending[0]
    ref = frozen_time_properties(replace(v, bending=(replace(
        b, omega=b.omega * 1.1, phi_tvc=b.phi_tvc * 0.7, sigma_imu=b.sigma_imu * 1.4),)), t)
    _close(bend, ref.bending, ("omega", "phi_tvc", "sigma_tvc", "phi_imu", "sigma_imu",
                               "damping_ratio", "generalized_mass"))
    # the IMU moved by 0.25 m: phi_imu + sigma_imu * 0.25 to first order (its docstring)
    np.testing.assert_allclose(bend.phi_imu[1], ref.bending_phi_imu + 0.25
                               * ref.bending_sigma_imu, rtol=RTOL)


def test_pendula_frequency_scale_and_hinge_offset_closed_form():
    v, ctx, t = _ctx("demonstrator", ("tanks.LOX.slosh_frequency", 0.5, 2.0),
                     ("tanks.LH2.hinge_offset", -0.5, 0.5))
    x = np.array([[1.25, 0.2]])
    pend, _ = st.pendula(ctx.bound, x, ctx.props.slosh)
    lox = np.array([n.startswith("LOX") for n in ctx.props.slosh_names])
    s = ctx.props.slosh
    np.testing.assert_allclose(pend.length[0][:, lox], s.length[:, lox] / 1.25**2, rtol=1e-15)
    np.testing.assert_allclose(pend.x_mass[0][:, ~lox], s.x_mass[:, ~lox] + 0.2, rtol=1e-15)
    np.testing.assert_allclose(pend.x_hinge[0], pend.x_mass[0] + pend.length[0], rtol=1e-15)
    dry, _ = st.dry_structure(ctx.bound, x, v.structure)
    rigid, _ = st.rigid_body(ctx.props, v.structure, dry, pend)
    # the whole vehicle's CG moves by the LH2 pendula's mass times the offset over m_tot
    shift = (s.mass[:, ~lox].sum(axis=1) * 0.2) / ctx.props.mass_total
    np.testing.assert_allclose(rigid.x_cg_total[0] - ctx.props.x_cg_total, shift, rtol=1e-9)
    np.testing.assert_allclose(rigid.mass[0], ctx.props.mass, rtol=1e-15)


def test_every_failure_reason_is_kept_in_the_stated_order():
    v, ctx, t = _ctx("demonstrator", ("structure.mass", -1.0, 2.0),
                     ("structure.inertia", -1.0, 2.0), ("tanks.*.slosh_frequency", -1.0, 2.0),
                     ("tanks.LOX.slosh_mass", 0.0, 50.0), ("tanks.*.damping_ratio", -1.0, 1.0))
    x = np.array([[-0.5, -0.5, -1.0, 40.0, -0.1],     # five faults
                  [1.0, 1.0, 1.0, 1.0, 0.01],         # none
                  [-0.5, 1.0, 1.0, 1.0, 0.01]])       # one
    P, reason = perturbed_properties(ctx.bound, v, ctx.props, x)
    got = reason[0].split("; ")
    assert got[:3] == ["non-positive slosh frequency scale",
                       "slosh mass scale puts more liquid in the pendula of tank 'LOX' than it "
                       "holds", "non-positive dry mass"]
    assert "non-positive dry inertia" in got and "negative slosh damping ratio" in got
    order = [next(i for i, r in enumerate(REASON_ORDER)
                  if r.split("'")[0] == g.split("'")[0]) for g in got]
    assert order == sorted(order) and len(set(got)) == len(got)
    assert reason[1] == "" and reason[2] == "non-positive dry mass"
    assert P.batch_shape == (3, t.size)
    assert all(np.isfinite(a).all() for a in P.arrays().values() if a.dtype.kind == "f")


def test_nominal_values_leave_the_properties_unchanged():
    v, ctx, t = _ctx("expendable", ("structure.mass", 0.9, 1.1), ("engine.thrust", 0.9, 1.1),
                     ("tanks.*.slosh_mass", 0.5, 1.5), ("bending.1.omega", 0.9, 1.1))
    P, reason = perturbed_properties(ctx.bound, v, ctx.props, [[1.0, 1.0, 1.0, 1.0]])
    assert reason[0] == ""
    for name, a in ctx.props.arrays().items():
        np.testing.assert_allclose(P.arrays()[name][0], a, rtol=1e-13, err_msg=name)


@pytest.mark.parametrize("flags, expected", [
    ([], ["", ""]),
    ([(np.array([True, False]), "a"), (np.array([True, True]), "b")], ["a; b", "b"]),
])
def test_reasons_join(flags, expected):
    assert list(st.reasons(flags, 2)) == expected


def test_loop_reasons_follow_the_property_reasons():
    v, ctx, t = _ctx("demonstrator", ("structure.mass", -1.0, 2.0), ("actuator.omega", -1, 2),
                     ("controller.delay", -0.1, 0.1), n=3)
    from gnc_slosh.dispersions.perturb import controller_values
    x = np.array([[-0.5, -1.0, -0.01], [1.0, 1.0, 0.02], [1.0, 1.0, -0.01]])
    cv = controller_values(ctx.bound, ctx.controller, x)
    assert list(cv["reason"]) == ["non-positive servo frequency; negative loop delay", "",
                                  "negative loop delay"]
    _, reason = perturbed_properties(ctx.bound, v, ctx.props, x)
    assert list(st.join(reason, cv["reason"])) == [
        "non-positive dry mass; non-positive servo frequency; negative loop delay", "",
        "negative loop delay"]
