"""``[design] start``: a retune warm-started from an existing controller's schedule, and
``[structure] zeta_min``, the floor on the section damping ratios.

* the requirements file names the controller (a path next to it, or a bundled name), and bad
  values name the file, the field and the value;
* :meth:`StartSchedule.theta` inverts :func:`~gnc_slosh.synthesis.schedule.scheduled_controller`
  at the breakpoints and, between them, gives the schedule as flown (the gains and the section
  frequencies and damping ratios interpolated linearly, checked with ``np.interp`` on the
  controller file's columns);
* a controller that the tuned structure cannot represent is refused before any design;
* the engine keeps the start schedule at a design time where it meets that point's hard
  constraints, and otherwise gives it to the design as the first warm start.
"""

import dataclasses

import numpy as np
import pytest

from gnc_slosh.description import load_vehicle
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.controller import load_controller
from gnc_slosh.description.controller_writer import dump_controller
from gnc_slosh.description.requirements import load_requirements
from gnc_slosh.errors import InputError
from gnc_slosh.synthesis.schedule import scheduled_controller
from gnc_slosh.tuning.start import start_schedule

REQ = bundled_path("expendable_nominal_requirements", "requirements")


def _req(tmp_path, line):
    text = REQ.read_text().replace("[design]\n", f"[design]\n{line}\n")
    (tmp_path / "req.toml").write_text(text)
    return tmp_path / "req.toml"


@pytest.fixture(scope="module")
def expendable():
    return load_vehicle(bundled_path("expendable", "vehicle"))


def test_start_names_a_bundled_or_a_neighbouring_controller(tmp_path):
    req = load_requirements(_req(tmp_path, 'start = "expendable_nominal_tuned_controller"'))
    assert req.design.start == bundled_path("expendable_nominal_tuned_controller", "controller")
    (tmp_path / "mine.toml").write_text(bundled_path(
        "expendable_nominal_tuned_controller", "controller").read_text())
    req = load_requirements(_req(tmp_path, 'start = "mine.toml"'))
    assert req.design.start == tmp_path / "mine.toml"
    assert load_requirements(REQ).design.start is None


@pytest.mark.parametrize("value, words", [
    ('"expendable_tuned_controlr"', "did you mean 'expendable_tuned_controller'"),
    ('"sub/none.toml"', "no such file"),
    ("3", "must be a controller file"),
])
def test_bad_start_names_file_field_and_value(tmp_path, value, words):
    with pytest.raises(InputError) as e:
        load_requirements(_req(tmp_path, f"start = {value}"))
    msg = str(e.value)
    assert "req.toml" in msg and "design.start" in msg and words in msg


def test_theta_inverts_the_schedule_and_interpolates_as_flown(tmp_path, expendable):
    rng = np.random.default_rng(28)
    times = np.array([0.0, 50.0, 140.0])
    th = np.column_stack([-rng.uniform(0.1, 1.0, (3, 2))]
                         + [np.log(rng.uniform(lo, hi, 3)) for _ in range(2)
                            for lo, hi in ((5.0, 300.0), (1e-3, 1.0), (5.0, 300.0),
                                           (0.05, 3.0))])
    ctrl = scheduled_controller(times, th)
    path = tmp_path / "start.toml"
    dump_controller(ctrl, path)
    req = load_requirements(_req(tmp_path, 'start = "start.toml"'))
    s = start_schedule(req, expendable)
    for k, t in enumerate(times):
        assert np.allclose(s.theta(t), th[k], rtol=0, atol=1e-12)
    t = 20.0   # (between 0 and 50 s: linear in the file's columns)
    c = load_controller(path)
    want = [-np.interp(t, times, c.gains.attitude), -np.interp(t, times, c.gains.rate)]
    for f in c.filters:
        want += [np.log(np.interp(t, times, getattr(f, k)))
                 for k in ("omega_zero", "zeta_zero", "omega_pole", "zeta_pole")]
    assert np.allclose(s.theta(t), want, rtol=0, atol=1e-12)


def test_start_outside_the_structure_is_refused(tmp_path, expendable):
    base = load_requirements(_req(tmp_path, 'start = "expendable_nominal_tuned_controller"'))
    one = dataclasses.replace(base, structure=dataclasses.replace(base.structure, sections=1))
    with pytest.raises(InputError, match=r"design\.start.*needs 1 filter\(s\) of kind"):
        start_schedule(one, expendable)
    base2 = load_requirements(_req(tmp_path, 'start = "expendable_controller"'))
    with pytest.raises(InputError, match=r"design\.start.*filters are \['notch'\]"):
        start_schedule(base2, expendable)
    text = bundled_path("expendable_nominal_tuned_controller", "controller").read_text()
    (tmp_path / "drift.toml").write_text(text.replace("[gains]\n", "[gains]\ndrift = [0.01]\n"))
    with pytest.raises(InputError, match=r"design\.start.*drift gains"):
        start_schedule(load_requirements(_req(tmp_path, 'start = "drift.toml"')), expendable)
    short = scheduled_controller([0.0, 100.0], np.tile([-0.1, -0.3] + [0.0] * 8, (2, 1)))
    dump_controller(short, tmp_path / "short.toml")
    req = load_requirements(_req(tmp_path, 'start = "short.toml"'))
    with pytest.raises(InputError, match=r"\[0, 100\] s does not cover the trajectory"):
        start_schedule(req, expendable)


@pytest.mark.parametrize("holds", [False, True])
def test_every_design_point_starts_from_the_start_schedule(tmp_path, monkeypatch, expendable,
                                                           holds):
    """Stand-ins for the point designer: ``evaluate`` says whether the start's parameters meet
    the point's hard constraints, ``design`` records the warm starts of its first call at each
    time (later calls are the engine's repairs) and returns the first.  Where the start holds
    it is kept without a design; where it does not, it is the first warm start."""
    from gnc_slosh.tuning import engine
    from gnc_slosh.tuning.designer import PointDesigner
    req = load_requirements(_req(tmp_path, 'start = "expendable_nominal_tuned_controller"'))
    req = dataclasses.replace(req, design=dataclasses.replace(
        req.design, times=np.array([0.0, 70.0, 140.0]), bending_frequency_scales=(),
        bending_corner={}, verify_step=0.0))
    s = start_schedule(req, expendable)
    seen: dict = {}

    def design(self, t, nb, warm, extra=(), deadline=None):
        seen.setdefault(t, [np.array(w) for w in warm])
        return np.array(warm[0]), 0.0, -1.0

    def evaluate(self, t, nb, theta):
        return np.array(theta), 0.0, -1.0 if holds else 1.0

    monkeypatch.setattr(PointDesigner, "design", design)
    monkeypatch.setattr(PointDesigner, "evaluate", evaluate)
    said: list = []
    engine.tune(expendable, req, progress=said.append)
    if holds:   # (no new design; the three start points then fail between them, and the
        # engine's repairs, not checked here, follow)
        for k, t in enumerate((0, 70, 140)):
            assert any(m.startswith(f"design point {k + 1} at t = {t} s: the start holds")
                       for m in said)
            assert not any(m.startswith(f"design point {k + 1} at t = {t} s (") for m in said)
        return
    assert sorted(seen) == [0.0, 70.0, 140.0]
    for t, warm in seen.items():
        assert np.array_equal(warm[0], s.theta(t))
    assert len(seen[0.0]) == 1 and len(seen[70.0]) == 2   # (then the neighbours' designs)


def test_zeta_min_floors_the_sections_and_the_start(tmp_path, expendable):
    """``[structure] zeta_min``: the section bounds of the design start there, and a start
    controller's deeper notch (the bundled one's numerator damping is about 1.5e-4 at 3 s) is
    raised to it."""
    from gnc_slosh.synthesis.schedule import section_bounds
    lo, hi = section_bounds(2, 400.0, 20.0, 0.05)
    assert np.allclose(np.exp(lo[[3, 5, 7, 9]]), 0.05) and np.allclose(np.exp(hi[[3, 5]]), 20)
    assert np.allclose(np.exp(section_bounds(2)[0][[3, 5]]), 1e-4)
    text = REQ.read_text().replace("sections = 2\n", "sections = 2\nzeta_min = 0.05\n")
    text = text.replace("[design]\n", '[design]\nstart = "expendable_nominal_tuned_controller"\n')
    (tmp_path / "req.toml").write_text(text)
    req = load_requirements(tmp_path / "req.toml")
    assert req.structure.zeta_min == 0.05
    ctrl = load_controller(req.design.start)
    assert ctrl.filters[0].at(3.0)[1] < 1e-3
    th = start_schedule(req, expendable).theta(3.0)
    assert np.isclose(np.exp(th[3]), 0.05) and np.all(np.exp(th[[3, 5, 7, 9]]) >= 0.05 - 1e-12)


@pytest.mark.parametrize("value, words", [("0", "must be positive"), ("2.0", "must be <= 1"),
                                          ("nan", "")])
def test_bad_zeta_min_names_file_field_and_value(tmp_path, value, words):
    text = REQ.read_text().replace("sections = 2\n", f"sections = 2\nzeta_min = {value}\n")
    (tmp_path / "req.toml").write_text(text)
    with pytest.raises(InputError) as e:
        load_requirements(tmp_path / "req.toml")
    assert "req.toml" in str(e.value) and "structure.zeta_min" in str(e.value)
    assert words in str(e.value)
