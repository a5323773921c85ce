"""Continuation of slosh poles and zeros (issue 17): equal to the eigen-decomposition reference
(``_track(frozen_time_analysis(...))``) on both bundled vehicles, with modes freezing, on random
perturbations of them, and when continuation is forced to fail (two modes colliding)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gnc_slosh import load_vehicle
from gnc_slosh.analysis import _continuation as C
from gnc_slosh.analysis.danger_zone import _track, frozen_time_analysis
from gnc_slosh.models.stack import pitch_plane_models
from gnc_slosh.properties import frozen_time_properties

ROOT = Path(__file__).resolve().parents[1]


def _vehicle(name, frozen=False):
    v = load_vehicle(ROOT / "vehicles" / f"{name}.toml")
    return replace(v, min_fill_ratio=2.0) if frozen else v


def _compare(v, n):
    acts = ("tvc",) + (("fin",) if v.fins is not None else ())
    props = frozen_time_properties(v, np.linspace(*v.trajectory.span, n))
    stack = pitch_plane_models(props)
    ref = _track({"props": props, "analysis": frozen_time_analysis(stack, acts)})["analysis"]
    got = C.tracked_analysis(stack, acts)
    np.testing.assert_allclose(got["pole"], ref.pole, rtol=1e-9, atol=0)
    for key in ("omega_pole", "omega_zero"):
        np.testing.assert_allclose(got[key][ref.defined], getattr(ref, key)[ref.defined],
                                   rtol=1e-9)
    assert np.array_equal(got["defined"], ref.defined)
    assert np.array_equal(got["stable"], ref.stable)
    return got


@pytest.mark.parametrize("frozen", [False, True], ids=["nominal", "freezing"])
@pytest.mark.parametrize("name", ["demonstrator", "expendable"])
def test_continuation_equals_reference(name, frozen):
    got = _compare(_vehicle(name, frozen), 1500)
    assert got["n_reference"] < 1500 or name == "expendable"


def _perturbed(v, rng):
    """The vehicle with its tanks' radii and the trajectory's thrust scaled at random."""
    tanks = tuple(replace(t, radius=t.radius * rng.uniform(1.0, 1.2)) for t in v.tanks)
    traj = replace(v.trajectory, thrust=v.trajectory.thrust * rng.uniform(0.9, 1.1))
    return replace(v, tanks=tanks, trajectory=traj)


@pytest.mark.parametrize("seed", range(4))
def test_continuation_equals_reference_on_perturbed_vehicles(seed):
    rng = np.random.default_rng(seed)
    for name in ("demonstrator", "expendable"):
        _compare(_perturbed(_vehicle(name), rng), 400)


def test_forced_collision_falls_back(monkeypatch):
    """With the isolation threshold above every pole spacing, every followed pole counts as
    colliding: every block falls back to the reference, with the same results."""
    monkeypatch.setattr(C, "ISO", 10.0)
    got = _compare(_vehicle("demonstrator"), 300)
    assert got["n_reference"] >= 300


def test_collision_detected():
    """Two diagonal pencils whose eigenvalues meet: i and i(1 + 1e-3 - 2e-3 x) cross at x = 0.5.
    Newton follows each exactly where they are apart (closed form), and the block through
    the collision is unsafe (isolation fails), the blocks clear of it are safe."""
    from gnc_slosh._core import _newton
    x = np.linspace(0.0, 1.0, 101)
    n = x.size
    w2 = np.stack([np.ones(n), (1.0 + 1e-3 - 2e-3 * x) ** 2], axis=1)    # omega^2
    Q2 = np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
    Q0 = np.zeros((n, 2, 2))
    Q0[:, 0, 0], Q0[:, 1, 1] = w2[:, 0], w2[:, 1]
    anchors = np.array([0, 25, 60, 100])
    lam0 = 1j * np.sqrt(w2[anchors[:-1]])
    vals, _, _, safe, _ = _newton.follow(Q2, np.zeros((n, 2, 2)), Q0, np.zeros((n, 2, 0)),
                                         anchors, lam0)
    assert safe.tolist() == [True, False, True]
    ok = np.r_[0:25, 60:101]
    np.testing.assert_allclose(vals[ok], 1j * np.sqrt(w2[ok]), rtol=1e-12)
