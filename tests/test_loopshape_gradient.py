"""The gradients of the loop-shape constraints used by the optimisers.

:meth:`LoopConstraints.weighted_gradient` (the reverse-mode chain rule behind phase 1's smooth
maximum) and the penalty's gradient (:meth:`LoopConstraints.__call__`, computed at the binding
frequency only) against central differences of the violations (the independent check) and
against the full Jacobian of :meth:`LoopConstraints.violations`.
"""

from __future__ import annotations

import numpy as np
import pytest

from gnc_slosh.errors import InputError
from gnc_slosh.synthesis.loopshape import LoopConstraints, NicholsRegion
from gnc_slosh.synthesis.schedule import attitude_block

from test_tune_robust import SERVO, _rigid_plant

TH = np.array([-4.0, -1.4, np.log(60), np.log(0.7), np.log(30), np.log(0.7)])


def _constraints(**kw):
    """Two rigid-body models (different aerodynamics), the delay-margin region, a band and
    a crossover range: every kind of violation."""
    return LoopConstraints([_rigid_plant(), _rigid_plant(mu_a=6.0, mu_c=2.5)],
                           attitude_block(1), servo=SERVO,
                           region=NicholsRegion(delay_margin=0.3),
                           gain_bands=((20.0, 200.0, -10.0),), crossover=(0.5, 20.0), **kw)


@pytest.mark.parametrize("band_models", [None, 1])
def test_weighted_gradient_matches_finite_differences(band_models):
    """Weights on the smooth violations (one-sided differences agree): the weighted gradient
    along a random direction equals the central difference of the weighted sum (h = 1e-6,
    1e-6 relative), and equals the full Jacobian times the weights (1e-12)."""
    lc = _constraints(band_models=band_models)
    v, dv = lc.violations(TH, derivative=True)
    h = 1e-6
    rng = np.random.default_rng(11)
    d = rng.normal(size=TH.size)
    v_p, v_m = lc.violations(TH + h * d)[0], lc.violations(TH - h * d)[0]
    smooth = np.isfinite(v) & (np.abs((v_p - v) - (v - v_m)) < 1e-2 * h)
    assert smooth.sum() > 0.8 * v.size
    w = np.where(smooth, rng.uniform(0.0, 1.0, v.size), 0.0)
    g = lc.weighted_gradient(TH, w)
    fd = (w @ v_p - w @ v_m) / (2 * h)
    assert d @ g == pytest.approx(fd, rel=1e-6)
    np.testing.assert_allclose(g, np.real(dv) @ w, rtol=1e-12, atol=1e-12 * np.abs(g).max())
    with pytest.raises(InputError, match="one weight per violation"):
        lc.weighted_gradient(TH, w[:-1])


def test_penalty_gradient_is_that_of_the_largest_violation():
    """The exact penalty and its gradient, computed at the binding frequency only, equal the
    weight times the largest violation and its column of the full Jacobian (a start that
    violates the band, and one that violates the Nichols region)."""
    for th in (TH, TH + np.array([1.5, 0.8, 0.0, 0.0, 0.0, 0.0])):
        lc = _constraints()
        v, dv = lc.violations(th, derivative=True)
        i = int(np.argmax(v))
        assert v[i] > 0
        f, g = lc(th)
        assert f == lc.weight * v[i]
        np.testing.assert_allclose(g, lc.weight * np.real(dv[:, i]), rtol=1e-12,
                                   atol=1e-14 * np.abs(g).max())


def test_weighted_gradient_ignores_a_nan_loop_value_of_zero_weight():
    """A NaN plant response at one model and frequency (weight 0 there) leaves the weighted
    gradient equal to the full Jacobian's, restricted to the finite violations (it zeroed the
    whole gradient, which stops L-BFGS-B as if converged)."""
    lc = _constraints()
    lc._G = lc._G.copy()
    lc._G[0, :, 5] = np.nan
    v, dv = lc.violations(TH, derivative=True)
    fin = np.isfinite(v)
    assert 0 < (~fin).sum() < fin.size
    w = np.where(fin, 1.0, 0.0) / fin.sum()
    ref = np.where(fin[None], np.nan_to_num(np.real(dv)), 0.0) @ w
    g = lc.weighted_gradient(TH, w)
    assert np.abs(ref).max() > 0.1
    np.testing.assert_allclose(g, ref, rtol=1e-10, atol=1e-12)
