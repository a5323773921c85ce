"""Checking helpers of benchmarks/bench_margins.py on an analytic loop.

Loop: L(s) = 2 sqrt(2) / (s + 1)^3 (three unit lags in series).  By hand:
|L(jw)| = 2 sqrt(2) / (1 + w^2)^(3/2), so the only gain crossover is w = 1 rad/s;
arg L(jw) = -3 atan(w), so the only phase crossover (arg = -pi) is w = sqrt(3) rad/s.
d ln|L| / d ln w = -3 w^2 / (1 + w^2) = -1.5 at w = 1, hence a gain residual of
1.5 * 1e-4 (first order) at w = 1 + 1e-4.
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("bench_margins",
                                               ROOT / "benchmarks" / "bench_margins.py")
bm = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = bm  # dataclasses resolve annotations through sys.modules
_spec.loader.exec_module(bm)

K = 2.0 * np.sqrt(2.0)
WG, WP = 1.0, np.sqrt(3.0)
A = np.array([[[-1.0, 0.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, -1.0]]])
B = np.array([[[1.0], [0.0], [0.0]]])
C = np.array([[[0.0, 0.0, K]]])
D = np.zeros((1, 1, 1))


def _classify(gnc_gain, gnc_phase, pc_gain, pc_phase):
    case = (0, *(np.sort(np.asarray(x, float)) for x in (gnc_gain, gnc_phase, pc_gain,
                                                          pc_phase)))
    return bm.classify_disagreements([case], A, B, C, D, npts=2001)[0]


def test_dense_values_match_the_transfer_function():
    w = np.array([1e-3, 0.5, WG, WP, 10.0, 1e6])
    L = bm.dense_loop_values(A, B, C, D, 0, w)
    np.testing.assert_allclose(L, K / (1j * w + 1.0) ** 3, rtol=1e-12)


def test_brute_force_finds_the_analytic_crossovers():
    wg, wp = bm.brute_force(A, B, C, D, 0, npts=20_000)
    np.testing.assert_allclose(wg, [WG], rtol=1e-12)
    np.testing.assert_allclose(wp, [WP], rtol=1e-12)


def test_match_crossings_one_to_one():
    a_only, b_only = bm.match_crossings([1.0, 2.0, 3.0], [1.0 + 1e-9, 2.5, 3.0])
    assert a_only.tolist() == [1] and b_only.tolist() == [1]


@pytest.mark.parametrize("pc_phase, label", [
    ([WP, 1e8], bm.PC_FALSE_HIGH),
    ([WP, WP * (1 + 1e-8)], bm.PC_DUPLICATE),
    ([WP, WP * (1 + 5e-4)], bm.PC_MISPLACED),
    ([], bm.PC_MISSED),
])
def test_python_control_errors(pc_phase, label):
    findings = _classify([WG], [WP], [WG], pc_phase)
    assert [f["finding"] for f in findings] == [label]
    assert bm.explained(findings)


def test_false_crossing_in_band_has_its_residual():
    # |L(j 0.5)| = 2 sqrt(2) / 1.25^1.5
    (f,) = _classify([WG], [WP], [0.5, WG], [WP])
    assert f["finding"] == bm.PC_FALSE_BAND
    assert f["residual_python_control"] == pytest.approx(np.log(K / 1.25 ** 1.5), rel=1e-12)


def test_inaccurate_crossing_compares_residuals():
    (f,) = _classify([WG], [WP], [WG * (1 + 1e-4)], [WP])
    assert f["finding"] == bm.PC_INACCURATE
    assert f["residual_python_control"] == pytest.approx(1.5e-4, rel=1e-3)
    assert f["residual_gnc_slosh"] < 1e-12


def test_misplaced_crossing_missing_from_gnc_slosh_is_its_error():
    (f,) = _classify([WG], [], [WG], [WP * (1 + 5e-4)])
    assert f["finding"] == bm.GNC_MISSED
    assert f["w_true_rad_s"] == pytest.approx(WP, rel=1e-12)
    assert not bm.explained([f])


def test_gnc_slosh_crossing_without_sign_change_is_its_error():
    (f,) = _classify([WG, 2.0], [WP], [WG], [WP])
    assert f["finding"] == bm.GNC_UNVERIFIED
    assert not bm.explained([f])
