"""``[design] robust_bands = false``: the scaled-bending vehicles held to the margins only.

At a dispersion box's corner (the bending mode less damped and more strongly coupled) the
gain-stabilised band limit of the nominal mode need not hold: what the Monte Carlo verdicts
of ``gnc-slosh dispersions`` require there are the margins (the mode may be phase-stabilised).
Checked against independent constructions: the constraints split into two
:class:`~gnc_slosh.synthesis.loopshape.LoopConstraints` (bands on the nominal models, the
Nichols region alone on the scaled ones), and the scaled vehicles' verification against
:func:`gnc_slosh.tuning.verify` with requirements that carry no band.
"""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.controller import load_controller
from gnc_slosh.description.requirements import DesignOptions, requirements_from_dict
from gnc_slosh.errors import InputError
from gnc_slosh.synthesis.loopshape import LoopConstraints
from gnc_slosh.tuning import verify
from gnc_slosh.tuning.robust import scaled_vehicles, verify_bending

CORNER = {"damping_ratio": 0.5, "phi_tvc": 1.2, "sigma_imu": 1.2}


def _bundled_requirements():
    with open(bundled_path("expendable_nominal_requirements", "requirements"), "rb") as f:
        return tomllib.load(f)


def test_robust_bands_is_read_and_bad_values_are_named():
    data = _bundled_requirements()
    assert requirements_from_dict(data, "r.toml").design.robust_bands is True   # the default
    data["design"]["robust_bands"] = False
    assert requirements_from_dict(data, "r.toml").design.robust_bands is False
    for bad in ("no", 0, 1.0):
        data["design"]["robust_bands"] = bad
        with pytest.raises(InputError, match=r"r\.toml.*design\.robust_bands.*true or false"):
            requirements_from_dict(data, "r.toml")
    with pytest.raises(InputError, match="robust_bands"):
        DesignOptions(robust_bands="yes")


def _slice(tmp_path):
    from test_tune_families import SLICE, _bundled_designs, _slice_files

    from gnc_slosh.tuning.designer import PointDesigner
    vehicle, req = _slice_files(tmp_path)
    req = dataclasses.replace(req, design=dataclasses.replace(
        req.design, bending_frequency_scales=(0.85, 1.0, 1.15), bending_corner=CORNER,
        robust_bands=False))
    _, designs = _bundled_designs(req)
    return vehicle, req, PointDesigner(vehicle, req), designs, SLICE


def test_bands_hold_on_the_leading_models_only(tmp_path):
    """``band_models = n``: the violations are those of the bands on the first n models and
    of the Nichols region on all of them, i.e. the larger of two separate constraint sets
    (pointwise and worst), and the designer builds exactly that with ``robust_bands = false``.
    The issue-28 design at 10.0 s: at the corner the band is broken by more than the margins
    are, so dropping the band there changes the verdict."""
    vehicle, req, des, designs, _ = _slice(tmp_path)
    theta = designs[10.0][0]
    times = [9.75, 10.0, 10.25]
    nominal = des.models(times)
    scaled = [m for v in des.scaled for m in des.models(times, v)]
    kw = dict(servo=req.hardware, region=des.region)
    bands = tuple(des.bands)
    split = LoopConstraints(nominal + scaled, des.block, gain_bands=bands,
                            band_models=len(nominal), **kw)
    a = LoopConstraints(nominal, des.block, gain_bands=bands, **kw).at(split.omega)
    b = LoopConstraints(scaled, des.block, **kw).at(split.omega)
    assert np.array_equal(split.pointwise(theta), np.maximum(a.pointwise(theta),
                                                             b.pointwise(theta)))
    assert split.worst(theta) == max(a.worst(theta), b.worst(theta))
    every = LoopConstraints(nominal + scaled, des.block, gain_bands=bands, **kw).at(split.omega)
    assert every.worst(theta) > split.worst(theta)
    # the penalty and its gradient are those of the binding constraint of the split set
    f, g = split(theta)
    assert f == pytest.approx(split.weight * max(split.worst(theta), 0.0), rel=1e-12)
    v, dv = split.violations(theta, derivative=True)
    i = int(np.argmax(v))
    want = split.weight * np.real(dv[:, i]) if v[i] > 0 else np.zeros_like(g)
    np.testing.assert_allclose(g, want, rtol=1e-10, atol=1e-12 * max(np.abs(want).max(), 1.0))
    # the designer's problem is the split one
    _, lc, _ = des._problem(10.0, [9.75, 10.25], ())
    assert lc._n_band == len(nominal) and len(lc._plants) == len(nominal) + len(scaled)


@pytest.mark.parametrize("bad", [-1, 99, 1.5, True])
def test_bad_band_models_are_refused(tmp_path, bad):
    _, req, des, _, _ = _slice(tmp_path)
    with pytest.raises(InputError, match="band_models"):
        LoopConstraints(des.models([10.0]), des.block, servo=req.hardware,
                        band_models=bad)


def test_scaled_vehicles_are_verified_on_the_margins_only(tmp_path):
    """``verify_bending`` with ``robust_bands = false`` equals ``verify`` of each scaled
    vehicle with requirements that have no band (same deficits, no band key), and with
    ``robust_bands = true`` it checks the band too."""
    vehicle, req, _, _, times = _slice(tmp_path)
    ctrl = load_controller(bundled_path("expendable_nominal_tuned_controller", "controller"))
    bw = verify_bending(vehicle, ctrl, req, times)
    bare = dataclasses.replace(req, gain_bands=())
    for (s, v), got in zip(scaled_vehicles(vehicle, req), bw.verifications):
        want = verify(v, ctrl, bare, times, continuous=False)
        assert set(got.deficits) == set(want.deficits)
        assert not any(k.startswith("gain_band") for k in got.deficits)
        for k in want.deficits:
            np.testing.assert_array_equal(got.deficits[k], want.deficits[k])
    full = dataclasses.replace(req, design=dataclasses.replace(req.design, robust_bands=True))
    bw_full = verify_bending(vehicle, ctrl, full, times)
    assert all("gain_band:bending_1_and_above" in v.deficits for v in bw_full.verifications)


# ------------------------------------------------------------------ [design] corners
CORNER_115 = {"scale": 1.15, **CORNER}


def test_corners_are_read_and_bad_ones_are_named():
    data = _bundled_requirements()
    data["design"]["corners"] = [CORNER_115, {"scale": 0.85, "damping_ratio": 0.5}]
    got = requirements_from_dict(data, "r.toml").design.corners
    assert [dict(c) for c in got] == [CORNER_115, {"scale": 0.85, "damping_ratio": 0.5}]
    for bad, field in (([{"damping_ratio": 0.5}], r"corners\[0\]\.scale"),
                       ([{"scale": 3.0}], r"corners\[0\]\.scale"),
                       ([CORNER_115, {"scale": 1.1, "omega": 2.0}], r"corners\[1\]\.omega"),
                       ([{"scale": 1.1, "phi_tvc": -1.0}], r"corners\[0\]\.phi_tvc"),
                       ({"scale": 1.1}, r"design\.corners"),
                       ([CORNER_115] * 5, r"design\.corners"),
                       ([{"scale": 1.0, "sigma_imu": 1.0}], r"corners\[0\].*nominal vehicle"),
                       ([CORNER_115, dict(CORNER_115)], r"corners\[1\].*repeats corners\[0\]")):
        data["design"]["corners"] = bad
        with pytest.raises(InputError, match=r"r\.toml.*" + field):
            requirements_from_dict(data, "r.toml")


def test_corner_vehicles_and_their_design_models(tmp_path):
    """Each corner is the vehicle with its bending fields scaled (checked against the vehicle
    description); the designer puts the nominal and the frequency-scaled models under the
    bands and the corners' models under the Nichols region only; the scaled verification
    checks the corners on the margins only, after the scaled vehicles."""
    from gnc_slosh.tuning.designer import PointDesigner
    from gnc_slosh.tuning.robust import corner_vehicles
    vehicle, req, _, _, times = _slice(tmp_path)
    req = dataclasses.replace(req, design=dataclasses.replace(
        req.design, bending_frequency_scales=(0.85, 1.15), bending_corner={},
        robust_bands=True, corners=(CORNER_115,)))
    (s, v), = corner_vehicles(vehicle, req)
    b0, b = vehicle.bending[0], v.bending[0]
    assert s == 1.15
    assert np.allclose(b.omega, 1.15 * np.asarray(b0.omega), rtol=1e-15)
    assert np.allclose(b.damping_ratio, 0.5 * np.asarray(b0.damping_ratio), rtol=1e-15)
    assert np.allclose(b.sigma_imu, 1.2 * np.asarray(b0.sigma_imu), rtol=1e-15)
    assert np.array_equal(b.phi_imu, b0.phi_imu)
    des = PointDesigner(vehicle, req)
    _, lc, _ = des._problem(10.0, [9.75, 10.25], ())
    assert len(lc._plants) == 3 * 4 and lc._n_band == 3 * 3
    # a dispersed sample's model (here a stand-in) joins the objective and the Nichols region,
    # not the bands: the dispersed verification checks the margins only
    extra = des.models([10.0], v)
    models, lc, _ = des._problem(10.0, [9.75, 10.25], extra)
    assert len(models) == 3 + 1 and models[3] is extra[0]
    assert len(lc._plants) == 3 * 4 + 1 and lc._n_band == 3 * 3
    ctrl = load_controller(bundled_path("expendable_nominal_tuned_controller", "controller"))
    bw = verify_bending(vehicle, ctrl, req, times)
    assert bw.scales == (0.85, 1.15, 1.15)
    assert "gain_band:bending_1_and_above" in bw.verifications[1].deficits
    want = verify(v, ctrl, dataclasses.replace(req, gain_bands=()), times, continuous=False)
    assert set(bw.verifications[2].deficits) == set(want.deficits)
    for k in want.deficits:
        np.testing.assert_array_equal(bw.verifications[2].deficits[k], want.deficits[k])
    # the worst case and the combined verification over the mixed set (bands on the scaled
    # vehicles, margins only at the corner): a band is the worst over the vehicles held to
    # it, a margin the worst over all three (a tune with corners crashed here with a KeyError)
    worst, comb = bw.worst(), bw.combined()
    band = "gain_band:bending_1_and_above"
    d = np.array([bw.verifications[i].deficits[band] for i in (0, 1)])
    i, k = np.unravel_index(int(np.argmax(d)), d.shape)
    assert worst[band]["deficit"] == d[i, k] and worst[band]["scale"] == bw.scales[i]
    assert bw.labels == ("x0.85", "x1.15",
                         "corner x1.15 (damping_ratio x0.5, phi_tvc x1.2, sigma_imu x1.2)")
    from gnc_slosh.tuning.engine import bending_text
    assert bending_text(bw).startswith("bending-frequency scales [0.85, 1.15] and 1 corner(s)")
    np.testing.assert_array_equal(comb.deficits[band], d.max(axis=0))
    for key in want.deficits:
        all3 = np.array([v.deficits[key] for v in bw.verifications])
        assert worst[key]["deficit"] == all3.max()
        np.testing.assert_array_equal(comb.deficits[key], all3.max(axis=0))
    assert set(comb.deficits) == set(bw.verifications[0].deficits)
