"""Continuous-time verification (issue 28 item 1): refined between samples, not on a grid.

Reference values: issue 28 reports, from ``controller_margins`` every 0.01 s and at 0.5 ms
around each edge, that the bundled ``expendable_tuned_controller`` is closed-loop unstable
over 4.5525-4.7220 s and 10.0045-10.2200 s and has a phase margin below 30 deg over
107.8805-107.9595 s; all three lie between the 0.25 s verification points of the tune that
wrote it.  The independent checks here recompute those spans with the plain margin engine on
a 0.01 s grid (the slow test: the whole trajectory; the fast one: 4.4-4.9 s).  The file is
kept as ``tests/data/issue28_expendable_tuned_controller.toml`` (the bundled one as of issue
28, with its ``[[gain_stabilisation]]`` limit), so that a retuned bundle does not change
the case.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gnc_slosh.analysis.continuous import Resolution, continuous_margins, nodes, spans
from gnc_slosh.analysis.loop import controller_margins
from gnc_slosh.cli import main
from gnc_slosh.description import load_vehicle
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.controller import load_controller
from gnc_slosh.description.requirements import load_requirements
from gnc_slosh.tuning import verify
from gnc_slosh.tuning.verification import verification_times

#: The expendable tuned controller of issue 28.
ISSUE28 = Path(__file__).parent / "data" / "issue28_expendable_tuned_controller.toml"
#: The bundled expendable vehicle of issue 28 (frozen: its borrowed bending data; the bundled
#: vehicle now carries bending data from its own mass distribution).
ISSUE28_VEHICLE = Path(__file__).parent / "data" / "issue28_expendable_vehicle.toml"

#: Edges of the spans located to the resolution's 0.5 ms; the issue's to 0.5 ms too.
EDGE_TOL = 1.5e-3


@pytest.fixture(scope="module")
def expendable():
    return (load_vehicle(ISSUE28_VEHICLE),
            load_controller(ISSUE28))


def _grid_unstable(vehicle, ctrl, t):
    return spans(t, ~controller_margins(vehicle, ctrl, t).closed_loop_stable)


def test_finds_the_unstable_window_the_grid_misses(expendable):
    """The issue's own case: 4.5525-4.7220 s, between the 0.25 s points 4.5 and 4.75."""
    vehicle, ctrl = expendable
    grid = np.array([4.25, 4.5, 4.75, 5.0])
    assert controller_margins(vehicle, ctrl, grid).closed_loop_stable.all()   # grid: a pass
    cm = continuous_margins(vehicle, ctrl, grid)
    (a, b), = cm.unstable_spans()
    assert abs(a - 4.5525) < EDGE_TOL and abs(b - 4.7220) < EDGE_TOL
    assert "closed loop unstable over 4.55" in cm.summary()
    # the edges are bracketed: the neighbours outside are stable samples within 0.5 ms
    t, st = cm.times, cm.stack.closed_loop_stable
    i, j = np.searchsorted(t, a), np.searchsorted(t, b)
    assert st[i - 1] and st[j + 1]
    assert t[i] - t[i - 1] <= 2 * cm.resolution.time_s
    assert t[j + 1] - t[j] <= 2 * cm.resolution.time_s
    # an independent check every 0.01 s agrees
    fine = np.round(np.arange(4.4, 4.9 + 1e-9, 0.01), 9)
    (fa, fb), = _grid_unstable(vehicle, ctrl, fine)
    assert a <= fa and fb <= b and fa - a < 0.01 and b - fb < 0.01


def test_a_gain_spike_between_grid_points_is_found():
    """A planted window: the loop gain of a controller that meets its margins is multiplied by
    4 (12 dB, more than its upper gain margin) at one breakpoint 30.3 s, ramping back within
    20 ms; the 1 s grid of the trajectory misses it, the refinement samples the controller's
    breakpoints and brackets the unstable window."""
    vehicle = load_vehicle(bundled_path("demonstrator", "vehicle"))
    ctrl = load_controller(bundled_path("demonstrator_hinf_controller", "controller"))
    g = ctrl.gains
    t_new = np.union1d(g.time, [30.28, 30.3, 30.32])
    k = np.interp(t_new, [30.28, 30.3, 30.32], [1.0, 4.0, 1.0], left=1.0, right=1.0)
    gains = dataclasses.replace(
        g, time=t_new, **{f: k * np.interp(t_new, g.time, getattr(g, f))
                          for f in ("attitude", "rate", "drift", "drift_rate")})
    spiked = dataclasses.replace(ctrl, gains=gains)
    assert 30.3 in nodes(vehicle, spiked, 0.0, 110.0)
    grid = np.arange(29.0, 32.0 + 1e-9, 1.0)
    assert controller_margins(vehicle, spiked, grid).closed_loop_stable.all()
    cm = continuous_margins(vehicle, spiked, grid)
    (a, b), = cm.unstable_spans()
    assert 30.28 < a < 30.3 < b < 30.32
    assert continuous_margins(vehicle, ctrl, grid).unstable_spans() == []


def test_tune_verification_is_continuous_and_says_so(expendable):
    vehicle, ctrl = expendable
    req = load_requirements(bundled_path("expendable_nominal_requirements", "requirements"))
    vt = verification_times(np.asarray(vehicle.trajectory.t, float), req.design.verify_step)
    vt = vt[(vt >= 104.0) & (vt <= 110.0)]
    grid = verify(vehicle, ctrl, req, vt, continuous=False)
    cont = verify(vehicle, ctrl, req, vt)
    assert grid.ok.all() and "fixed grid" in grid.verdict()
    # the phase margin is below 30 deg over 107.8805-107.9595 s (issue 28)
    (a, b), = cont.failing_spans()
    assert abs(a - 107.8805) < EDGE_TOL and abs(b - 107.9595) < EDGE_TOL
    assert cont.binding()[0] == "phase_margin"
    assert cont.verdict().startswith("continuous verification: every margin known to 0.05 dB")


def test_margin_resolution_between_accepted_neighbours(expendable):
    """Between neighbours that are not reported as jumps, every margin changes by at most the
    resolution, and a coarser resolution needs fewer samples."""
    vehicle, ctrl = expendable
    res = Resolution()
    cm = continuous_margins(vehicle, ctrl, [20.0, 21.0])
    jump = np.zeros(len(cm.stack) - 1, bool)
    for a, _, _ in cm.jumps:
        jump[np.searchsorted(cm.times, a)] = True
    for x, tol in ((cm.stack.gain_margin_upper_db, res.gain_db),
                   (cm.stack.phase_margin_deg, res.phase_deg)):
        x = np.clip(x, -res.gain_cap_db, res.gain_cap_db)
        d = np.abs(np.diff(x))[~jump]
        assert np.all(d[np.isfinite(d)] <= tol)
    coarse = continuous_margins(vehicle, ctrl, [20.0, 21.0], resolution=Resolution(
        gain_db=0.5, phase_deg=1.0, delay_rel=0.1, disk=0.05, band_db=0.5, crossover_dec=0.05,
        pole=0.9))
    assert len(coarse.stack) < len(cm.stack)


def test_margins_command_continuous_by_default_grid_on_request(expendable, tmp_path, capsys):
    """``gnc-slosh margins`` on the expendable tuned controller of issue 28: the trajectory-time
    grid passes (the false pass of issue 28), the default continuous verification fails and
    names the spans, and the controller file's loop-shape limit is in the report."""
    assert main(["margins", str(ISSUE28_VEHICLE), "--controller", str(ISSUE28),
                 "--out", str(tmp_path / "g"), "--quiet", "--grid"]) == 0
    assert "grid of the trajectory times only" in capsys.readouterr().out
    assert main(["margins", str(ISSUE28_VEHICLE), "--controller", str(ISSUE28),
                 "--out", str(tmp_path / "c"), "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "VIOLATED" in out and "(over 4.5" in out and ", 10.0" in out
    md = (tmp_path / "c" / "report.md").read_text()
    assert "continuous verification, the default" in md
    assert "|L| <= -3 dB over 15-300 rad/s" in md
    head = (tmp_path / "c" / "margins.csv").read_text().splitlines()[0]
    assert "band_bending_1_and_above_max_gain [dB]" in head


@pytest.mark.slow
def test_independent_check_every_10_ms_agrees(expendable):
    """Over the whole trajectory: every unstable 0.01 s sample lies in a span the continuous
    verification found, and each span it found contains 0.01 s samples where it is longer
    than 0.01 s (the issue's three spans among them)."""
    vehicle, ctrl = expendable
    cm = continuous_margins(vehicle, ctrl, verification_times(
        np.asarray(vehicle.trajectory.t, float), 0.25))
    found = cm.unstable_spans()
    # each edge lies between the last stable and the first unstable sample (0.5-1 ms apart)
    t_s = cm.times
    outer = [(t_s[np.searchsorted(t_s, a) - 1], t_s[np.searchsorted(t_s, b) + 1])
             for a, b in found]
    assert all(a - oa <= 2 * cm.resolution.time_s and ob - b <= 2 * cm.resolution.time_s
               for (a, b), (oa, ob) in zip(found, outer))
    fine = np.round(np.arange(0.0, 140.0 + 1e-9, 0.01), 9)
    st = controller_margins(vehicle, ctrl, fine).closed_loop_stable
    for t in fine[~st]:
        assert any(a < t < b for a, b in outer), t
    for a, b in found:
        if b - a > 0.01:
            assert np.any(~st[(fine >= a) & (fine <= b)])
    assert [round(a, 2) for a, _ in found] == [4.55, 10.0]
