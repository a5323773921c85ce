"""One design family along time (issue 28 item 2): the tune joins two design points whose
interpolated controller does not verify between them.

The case: a 0.5 s slice of the expendable ascent (9.75-10.25 s, the trajectory rows
interpolated from the bundled trajectory and the propellant masses of the full ascent at
those times) tuned to ``expendable_nominal_requirements`` at the fixed design times 9.75, 10.0 and
10.25 s.  The engine of main before issue 28 (run on this case while writing the test) designs
10.0 s into another family than 9.75 s and stops "verified" at its three grid times; between
them the loop breaks the -3 dB gain-stabilisation limit by 1.8 dB over 9.772-9.986 s (the
continuous verification).  The engine now verifies continuously, redesigns one point from
its neighbour's design and ends verified between the samples too.
"""

from pathlib import Path

import numpy as np
import pytest

from gnc_slosh.description import load_vehicle
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.requirements import load_requirements
from gnc_slosh.properties.frozen_time import propellant_mass
from gnc_slosh.tuning import verify, tune

#: The bundled expendable vehicle of issue 28 (frozen: its borrowed bending data; the bundled
#: vehicle now carries bending data from its own mass distribution).
ISSUE28_VEHICLE = Path(__file__).parent / "data" / "issue28_expendable_vehicle.toml"
SLICE = np.array([9.75, 10.0, 10.25])


def _slice_files(tmp_path):
    """Vehicle, trajectory and requirements files of the slice."""
    full = load_vehicle(ISSUE28_VEHICLE)
    tr = full.trajectory
    m = propellant_mass(full, SLICE)
    cols = {"time [s]": SLICE, "thrust [N]": tr.interp(tr.thrust, SLICE),
            "drag [N]": tr.interp(tr.drag, SLICE)}
    for j, tank in enumerate(full.tanks):
        cols[f"propellant_mass:{tank.name} [kg]"] = m[:, j]
    for name, unit in (("dynamic_pressure", "Pa"), ("mach", "-"), ("airspeed", "m/s"),
                       ("altitude", "m")):
        cols[f"{name} [{unit}]"] = tr.interp(getattr(tr, name), SLICE)
    rows = [",".join(cols)] + [",".join(repr(float(c[i])) for c in cols.values())
                               for i in range(SLICE.size)]
    (tmp_path / "slice.csv").write_text("\n".join(rows) + "\n")
    text = ISSUE28_VEHICLE.read_text()
    old_traj = 'default_trajectory = "../../gnc_slosh/data/vehicles/expendable_trajectory.csv"'
    assert old_traj in text
    text = text.replace(old_traj, 'default_trajectory = "slice.csv"')
    for j, tank in enumerate(full.tanks):
        old = f"initial_propellant = {tank.initial_propellant!r}"
        assert old in text
        text = text.replace(old, f"initial_propellant = {float(m[0, j])!r}")
    (tmp_path / "vehicle.toml").write_text(text)
    req = bundled_path("expendable_nominal_requirements", "requirements").read_text()
    req = req.replace('times = "auto"', "times = [9.75, 10.0, 10.25]")
    assert "times = [9.75" in req
    (tmp_path / "req.toml").write_text(req)
    return load_vehicle(tmp_path / "vehicle.toml"), load_requirements(tmp_path / "req.toml")


def test_slice_vehicle_is_the_ascent_at_those_times(tmp_path):
    """The slice's frozen-time properties equal the full ascent's at its rows."""
    from gnc_slosh.properties import frozen_time_properties
    vehicle, _ = _slice_files(tmp_path)
    full = load_vehicle(ISSUE28_VEHICLE)
    a = frozen_time_properties(vehicle, SLICE).as_columns()
    b = frozen_time_properties(full, SLICE).as_columns()
    assert a.keys() == b.keys()
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype.kind == "f":
            assert np.allclose(x, y, rtol=1e-9, atol=1e-9), k


@pytest.mark.slow
def test_tune_switches_families_and_verifies_between_samples(tmp_path):
    vehicle, req = _slice_files(tmp_path)
    said = []
    res = tune(vehicle, req, time_limit=1200.0, progress=said.append)
    assert any("design families differ" in s for s in said)
    assert res.ok and res.stop_reason.startswith("continuous verification: every margin")
    v = verify(vehicle, res.controller, req, SLICE)
    assert v.ok.all() and v.continuous is not None and v.continuous.complete


class _CopyDesigner:
    """A stand-in point designer whose redesign "from the other side" is the other side's
    design itself (the simplest member of its family), for a fast test of the join."""

    def design(self, t, neighbours, warm, deadline=None):
        return np.array(warm[0]), 0.0, -1.0

    def evaluate(self, t, neighbours, theta):
        return np.array(theta), 0.0, -1.0


def _bundled_designs(req):
    """The design points of the expendable tuned controller of issue 28 (the bundled one then,
    ``tests/data/issue28_expendable_tuned_controller.toml``), as the tune stores them
    (``attitude_block`` parameters: minus the gains, then log omega / zeta of each section)."""
    from gnc_slosh.description.controller import load_controller
    from pathlib import Path
    c = load_controller(Path(__file__).parent / "data"
                        / "issue28_expendable_tuned_controller.toml")
    g = c.gains
    cols = [-g.attitude, -g.rate]
    for f in c.filters:
        cols += [np.log(f.omega_zero), np.log(f.zeta_zero), np.log(f.omega_pole),
                 np.log(f.zeta_pole)]
    th = np.stack(cols, axis=1)
    return c, {float(t): (th[i], 0.8, -1.0) for i, t in enumerate(g.time)}


def test_join_keeps_a_redesign_only_when_the_span_verifies():
    """The issue-28 schedule between its design points 10.0 and 10.25 s (two families,
    unstable over 10.0049-10.2197 s): redesigning 10.25 s from the 10.0 s design verifies the
    span and is kept; with the 10.5 s point as well, neither redesign verifies the spans of
    its neighbours and nothing changes."""
    from gnc_slosh.tuning import engine
    from gnc_slosh.tuning.designer import schedule_controller
    vehicle = load_vehicle(ISSUE28_VEHICLE)
    req = load_requirements(bundled_path("expendable_nominal_requirements", "requirements"))
    ctrl, designs = _bundled_designs(req)
    assert np.allclose(schedule_controller(req, designs).gains.attitude, ctrl.gains.attitude)
    pair = {t: designs[t] for t in (10.0, 10.25)}
    vt = np.array([10.0, 10.25])
    v = verify(vehicle, schedule_controller(req, pair), req, vt)
    (a, b), = v.failing_spans()
    assert 10.0 < a < 10.01 and 10.2 < b < 10.25
    said = []
    joined, v2 = engine._join_families(vehicle, req, _CopyDesigner(), pair, v, vt, said.append,
                                       deadline=np.inf)
    assert np.array_equal(joined[10.25][0], pair[10.0][0]) and joined[10.0] is pair[10.0]
    assert v2.ok.all() and said == ["design families differ between t = 10 and 10.25 s: "
                                    "copy at 10.25 s from the design at 10 s"]
    three = {t: designs[t] for t in (9.75, 10.0, 10.25, 10.5)}
    vt = np.array(sorted(three))
    v = verify(vehicle, schedule_controller(req, three), req, vt)
    same, v3 = engine._join_families(vehicle, req, _CopyDesigner(), three, v, vt, said.append,
                                     deadline=np.inf)
    assert same is three and v3 is v and not v.ok.all()


def test_engine_joins_families_where_the_grid_fails_between_design_points(tmp_path,
                                                                          monkeypatch):
    """The engine with fixed design times 9.75, 10.0, 10.25 s and a stand-in designer that
    first returns the issue-28 designs (two families: unstable over 10.0049-10.2197 s) and,
    asked again, its warm start (the other side's design).  With a 0.1 s verification step the
    grid itself sees the instability (10.05 and 10.15 s): the engine joins the families and
    verifies between samples.  The engine before this test stopped there ("fixed design
    times: verification fails"): it joined families only once the grid held."""
    import dataclasses

    from gnc_slosh.tuning import engine
    from gnc_slosh.tuning.designer import PointDesigner
    vehicle, req = _slice_files(tmp_path)
    req = dataclasses.replace(req, design=dataclasses.replace(
        req.design, bending_frequency_scales=(), verify_step=0.1))
    _, designs = _bundled_designs(req)
    first = {9.75: designs[10.0], 10.0: designs[10.0], 10.25: designs[10.25]}
    calls: dict = {}

    def design(self, t, nb, warm, extra=(), deadline=None):
        calls[t] = calls.get(t, 0) + 1
        return first[t] if calls[t] == 1 else (np.array(warm[0]), 0.0, -1.0)

    monkeypatch.setattr(PointDesigner, "design", design)
    said: list = []
    res = engine.tune(vehicle, req, progress=said.append)
    assert "design families differ between t = 10 and 10.25 s: copy at 10.25 s from " \
           "the design at 10 s" in said
    assert res.ok and res.stop is engine.StopReason.VERIFIED
    assert res.verification.continuous is not None and res.verification.ok.all()
    assert np.allclose(res.points[-1].theta, designs[10.0][0])


def test_join_between_design_points_off_the_verification_grid():
    """Design points the continuous verification added lie off the grid of the verification
    times: the join checks the span of a point's neighbours at their own times too.  The tune
    of issue 28 with a corner and a start controller stopped with an internal error here (a
    span between two such points held no grid time, and the continuous verification got no
    sample).  Here: the issue-28 designs at 10.0 and 10.25 s (two families) at six points 0.05 s
    apart, the grid at 10.0 and 10.25 s only."""
    from gnc_slosh.analysis.continuous import continuous_margins
    from gnc_slosh.errors import InputError
    from gnc_slosh.tuning import engine
    from gnc_slosh.tuning.designer import schedule_controller
    vehicle = load_vehicle(ISSUE28_VEHICLE)
    req = load_requirements(bundled_path("expendable_nominal_requirements", "requirements"))
    _, designs = _bundled_designs(req)
    six = {t: designs[10.0 if t < 10.12 else 10.25] for t in (10.0, 10.05, 10.1, 10.15, 10.2,
                                                               10.25)}
    grid = np.array([10.0, 10.25])
    v = verify(vehicle, schedule_controller(req, six), req, grid)
    assert any(10.1 <= a and b <= 10.15 for a, b in v.failing_spans())
    said: list = []
    joined, v2 = engine._join_families(vehicle, req, _CopyDesigner(), six, v, grid,
                                       said.append, deadline=np.inf)
    assert "design families differ between t = 10.1 and 10.15 s: copy at 10.15 s from the " \
           "design at 10.1 s" in said
    assert v2.continuous is not None and v2.times[0] == 10.0 and v2.times[-1] == 10.25
    with pytest.raises(InputError, match="continuous_margins.*times.*at least one"):
        continuous_margins(vehicle, schedule_controller(req, six), np.array([]))
