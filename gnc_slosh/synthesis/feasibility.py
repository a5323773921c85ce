r"""Phase-1 search for the attitude-loop constraints: a stabilising controller that satisfies the
hard loop constraints, before (and independently of) the H-infinity objective.

The structured H-infinity design of :mod:`gnc_slosh.synthesis.schedule` minimises a closed-loop
norm with the constraints of :class:`~gnc_slosh.synthesis.loopshape.LoopConstraints` as an exact
penalty.  Started from a point far outside the feasible set (a rigid-body PD design that
destabilises a bending mode, say) the penalised problem often stalls in a poor local minimum.
The classical remedy is a phase-1 problem (Boyd & Vandenberghe 2004, *Convex Optimization*,
Sec. 11.4.1): minimise the largest constraint violation

.. math:: \min_\theta\ s(\theta) = \max_i v_i(\theta)
          \quad\text{subject to}\quad \alpha(A_{cl}(\theta)) < 0,

and hand its minimiser (feasible when :math:`s \le 0`) to the design as its start.  Here the
max is smoothed by the log-sum-exp

.. math:: s_\beta(\theta) = m + \frac{1}{\beta}\ln\sum_i e^{\beta(v_i - m)},
          \quad m = \max_i v_i, \qquad
          \max_i v_i \le s_\beta \le \max_i v_i + \frac{\ln N}{\beta},

with gradient :math:`\sum_i \pi_i \nabla v_i`, :math:`\pi = \mathrm{softmax}(\beta v)`,
minimised by L-BFGS-B within the parameter bounds for an increasing sharpness :math:`\beta`
(continuation, each stage started from the last).  Closed-loop stability (spectral abscissa
:math:`\alpha` of every design plant closed by the block, Padé delay) is a barrier: a trial step
that destabilises any plant is rejected (the line search backtracks).
"""

from __future__ import annotations

from collections.abc import Sequence
import time
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import minimize

from .._compare import ArrayEq
from .._core.linalg.hinf import hinf_norm_ss
from ..errors import InputError, SolverError
from ._plant import lower_lft, partition
from .loopshape import LoopConstraints
from .tunable import Block

__all__ = ["FeasibilityResult", "minimise_violation", "spectral_abscissa", "closed_loop_poles",
           "resonance_frequencies", "closed_loop_norm"]

_SHARPNESS = (10.0, 40.0, 150.0)
_REJECT = 1e6
_ZETA_RESONANCE = 0.3


@dataclass(frozen=True, eq=False)
class FeasibilityResult(ArrayEq):
    """Outcome of :func:`minimise_violation`.

    Attributes
    ----------
    theta : ndarray
        Best parameters found (the first start, clipped to the bounds, if none stabilises).
    worst : float
        Largest normalised violation at ``theta`` (<= 0: every constraint holds on the grid).
    abscissa : float
        Largest real part of the closed-loop poles over the plants at ``theta``, 1/s.
    stable : bool
        ``abscissa < 0``.
    start : int
        Index of the start that led to ``theta``.
    """

    theta: np.ndarray
    worst: float
    abscissa: float
    stable: bool
    start: int


def closed_loop_poles(parts: Sequence, block: Block, theta: np.ndarray) -> list | None:
    """Closed-loop poles of every plant closed by ``block(theta)``.

    Parameters
    ----------
    parts : sequence of Partition
        The plants, partitioned (:func:`gnc_slosh.synthesis._plant.partition`).
    block : tunable.Block
    theta : ndarray
        Block parameters.

    Returns
    -------
    list of ndarray or None
        The eigenvalues of each closed-loop state matrix, 1/s; None when the block's matrices
        are not finite or a loop is not well posed.

    Notes
    -----
    The closed loop is the lower LFT of each plant with the block (Zhou, Doyle & Glover 1996,
    Sec. 10.1).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        mats = block.matrices(theta)
    if not all(np.all(np.isfinite(M)) for M in mats):
        return None
    out = []
    for p in parts:
        try:
            Acl = lower_lft(p, *mats)[0]
        except SolverError:   # not well posed: no closed loop
            return None
        out.append(np.linalg.eigvals(Acl))
    return out


def spectral_abscissa(parts: Sequence, block: Block, theta: np.ndarray) -> float:
    """Largest real part of the closed-loop poles of every plant closed by ``block(theta)``.

    Parameters
    ----------
    parts : sequence of Partition
        As in :func:`closed_loop_poles`.
    block : tunable.Block
        The controller structure.
    theta : ndarray
        Its parameters.

    Returns
    -------
    float
        1/s; ``inf`` when the block's matrices are not finite or the loop is not well posed.

    Notes
    -----
    :math:`\\alpha = \\max_i \\max \\mathrm{Re}\\,\\lambda(A_{cl,i})` over the poles of
    :func:`closed_loop_poles`.
    """
    poles = closed_loop_poles(parts, block, theta)
    if poles is None:
        return np.inf
    return max(float(np.max(lam.real)) for lam in poles)


def resonance_frequencies(poles: Sequence[np.ndarray], *, zeta_max: float = _ZETA_RESONANCE
                          ) -> np.ndarray:
    r"""Damped frequencies of the lightly damped closed-loop poles, rad/s, ascending.

    Parameters
    ----------
    poles : sequence of ndarray
        Closed-loop poles (:func:`closed_loop_poles`), 1/s.
    zeta_max : float
        Damping ratio below which a pole counts as lightly damped.

    Returns
    -------
    ndarray
        :math:`\omega_d = |\mathrm{Im}\,\lambda|` of every pole with
        :math:`\mathrm{Im}\,\lambda > 0` and :math:`\zeta < \zeta_{max}`.

    Notes
    -----
    At a closed-loop pole :math:`\lambda = -\sigma + j\omega_d`, :math:`1 + L(\lambda) = 0`,
    so :math:`L(j\omega_d) = -1 - L'(\lambda)\,\sigma + O(\sigma^2)`: as
    :math:`\sigma \to 0` the loop passes within :math:`O(\sigma)` of the critical point at
    :math:`\omega_d`, over a band of width :math:`O(\sigma)` that a fixed grid misses.
    """
    lam = np.concatenate([np.asarray(p).ravel() for p in poles]) if len(poles) else np.zeros(0)
    wn = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = -lam.real / wn
    return np.unique(lam.imag[(lam.imag > 0) & (zeta < zeta_max)])


def minimise_violation(constraints: LoopConstraints, plants: Sequence[control.StateSpace],
                       starts: Sequence[np.ndarray], *, nmeas: int = 2, ncon: int = 1,
                       bounds: tuple[np.ndarray, np.ndarray] | None = None,
                       max_iter: int = 300, sharpness: Sequence[float] = _SHARPNESS,
                       refine: int = 4, stop_at: float | None = 0.0,
                       deadline: float | None = None) -> FeasibilityResult:
    """Phase 1: minimise the largest loop-constraint violation over stabilising parameters.

    Parameters
    ----------
    constraints : LoopConstraints
        The constraints (their block is the controller structure).
    plants : sequence of control.StateSpace
        Generalised plants whose closed loops must be stable (e.g.
        :func:`~gnc_slosh.synthesis.schedule.attitude_design_plant` of each design model).
    starts : sequence of ndarray
        Start parameters; unstable starts are skipped.
    nmeas, ncon : int
        Measurements and controls of the plants.
    bounds : (ndarray, ndarray), optional
        Lower and upper parameter bounds (e.g.
        :func:`~gnc_slosh.synthesis.schedule.section_bounds`).
    max_iter : int
        L-BFGS-B iterations per sharpness stage.
    sharpness : sequence of float
        The log-sum-exp sharpness :math:`\\beta` of each stage.
    refine : int
        Exchange rounds (:meth:`LoopConstraints.refine`): while the result meets the constraints
        on the grid but violates them between its points, those frequencies join the grid
        (``constraints`` is changed in place) and the last stage is solved again.
    stop_at : float or None
        Stop at the first start whose result has :math:`\\max_i v_i \\le` ``stop_at``
        (None: try every start).
    deadline : float, optional
        A ``time.perf_counter()`` value: once it has passed, L-BFGS-B stops at its next
        iteration (its callback), no further stage, exchange round or start begins, and the
        best point so far is returned.

    Returns
    -------
    FeasibilityResult

    Raises
    ------
    InputError
        No start, or starts of the wrong length.

    Notes
    -----
    Minimises :math:`s_\\beta(\\theta)` of the module docstring (Boyd & Vandenberghe 2004,
    Sec. 11.4.1, phase I by the maximum infeasibility) with a stability barrier.  The
    constraints are evaluated on the grid and also at the damped frequency of every lightly
    damped closed-loop pole (:func:`resonance_frequencies`): a pole driven towards the
    imaginary axis takes the loop through the critical point over a band narrower than any
    fixed grid spacing, and is seen there instead (its violation tends to that of the critical
    point; the resonance is close to the local maximiser in frequency, where by Danskin's
    theorem the gradient in :math:`\\theta` is that of the local maximum).  Each stage starts
    from the last stable stage end (the continuation), and a start returns the best of its
    stage ends and itself by the largest violation (grid and resonances), so no start ends
    worse than it began; the result is the start whose end point has the smallest such
    violation on the (refined) grid.
    """
    block = constraints.block
    starts = [np.asarray(s, float).ravel() for s in starts]
    if not starts:
        raise InputError("minimise_violation", "starts", starts, "needs at least one start")
    for s in starts:
        if s.size != block.n_params:
            raise InputError("minimise_violation", "starts", s.size,
                             f"each start needs {block.n_params} parameters")
    parts = [partition(P, nmeas, ncon) for P in plants]
    if bounds is not None:
        lo, hi = (np.asarray(b, float) for b in bounds)
        box = list(zip(lo, hi))
        starts = [np.clip(s, lo, hi) for s in starts]
    else:
        box = None

    lo_w, hi_w = float(constraints.omega[0]), float(constraints.omega[-1])

    def resonant(th):
        """The constraints at the closed-loop resonances (None: ``th`` does not stabilise)."""
        poles = closed_loop_poles(parts, block, th)
        if poles is None or max(float(np.max(lam.real)) for lam in poles) >= 0.0:
            return None
        w = resonance_frequencies(poles)
        return constraints.at(w[(w >= lo_w) & (w <= hi_w)])

    def exact(th):
        """Largest violation on the grid and at the closed-loop resonances (inf: unstable)."""
        at = resonant(th)
        return np.inf if at is None else max(constraints.worst(th), at.worst(th))

    def late() -> bool:
        return deadline is not None and time.perf_counter() > deadline

    def callback(intermediate_result):
        if late():
            raise StopIteration   # (scipy >= 1.11: minimize returns the current iterate)

    def solve(th, stages):
        best, w_best = th, exact(th)
        for beta in stages:
            if late():
                break
            def fun(x, beta=beta):
                sets = [constraints]
                vs = [constraints.violations(x)[0]]
                at = resonant(x)
                if at is not None and at.omega.size:
                    sets.append(at)
                    vs.append(at.violations(x)[0])
                v = np.concatenate(vs)
                if v.size == 0:
                    return 0.0, np.zeros(x.size)
                finite = np.isfinite(v)
                v = np.where(finite, v, _REJECT)
                m = float(v.max())
                e = np.exp(beta * (v - m))
                val = m + np.log(e.sum()) / beta
                # the gradient of the smooth maximum: the violations' gradients weighted by
                # the softmax (non-finite ones excluded), by the reverse-mode chain rule
                wts = np.split(np.where(finite, e, 0.0) / e.sum(), [vs[0].size])
                grad = sum(c.weighted_gradient(x, wi) for c, wi in zip(sets, wts))
                if at is None:
                    return _REJECT, grad
                return val, grad
            r = minimize(fun, th, jac=True, method="L-BFGS-B", bounds=box,
                         options={"maxiter": max_iter}, callback=callback)
            w = exact(r.x)
            if np.isfinite(w):   # stable: the continuation goes on from the stage's end
                th = r.x
                if w <= w_best:   # (and the best end is returned: never worse than the start)
                    best, w_best = r.x, w
        return best

    best = None
    for k, th in enumerate(starts):
        if best is not None and late():
            break
        if resonant(th) is None:
            continue
        if not (stop_at is not None and exact(th) <= stop_at
                and constraints.refine(th) == 0):   # (a feasible start is taken as it is)
            th = solve(th, sharpness)
        for _ in range(refine):   # exchange: violations between grid points join the grid
            if late() or exact(th) > 0 or constraints.refine(th) == 0:
                break
            th = solve(th, sharpness[-1:])
        w = exact(th)   # on the current (possibly refined) grid and the resonances
        if best is None or w < exact(best[1]):
            best = (w, th.copy(), k)
        if stop_at is not None and w <= stop_at:
            break
    if best is None:   # no stabilising start: report the first one as it is
        th = starts[0]
        a = spectral_abscissa(parts, block, th)
        return FeasibilityResult(theta=th, worst=constraints.worst(th), abscissa=a,
                                 stable=False, start=0)
    _, th, k = best
    a = spectral_abscissa(parts, block, th)
    return FeasibilityResult(theta=th, worst=exact(th), abscissa=a, stable=bool(a < 0), start=k)


def closed_loop_norm(plants: Sequence[control.StateSpace], block: Block, theta: np.ndarray, *,
                     nmeas: int = 2, ncon: int = 1) -> float:
    """Worst H-infinity norm, over ``plants``, of the closed loop ``w -> z`` with ``block(theta)``.

    Parameters
    ----------
    plants : sequence of control.StateSpace
        Generalised plants.
    block : tunable.Block
    theta : ndarray
        Block parameters.
    nmeas, ncon : int
        Measurements and controls of the plants.

    Returns
    -------
    float
        ``inf`` when a closed loop is unstable or not well posed.

    Notes
    -----
    The closed loop is the lower LFT (Zhou, Doyle & Glover 1996, Sec. 10.1), its norm the
    Hamiltonian bisection of :func:`gnc_slosh._core.linalg.hinf.hinf_norm_ss`.
    """
    mats = block.matrices(np.asarray(theta, float))
    g = 0.0
    for P in plants:
        try:
            A, B, C, D = lower_lft(partition(P, nmeas, ncon), *mats)
        except SolverError:
            return np.inf
        g = max(g, float(hinf_norm_ss(A, B, C, D)[0]))
    return g
