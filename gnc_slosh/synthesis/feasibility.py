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
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import minimize

from .._compare import ArrayEq
from .._core.hinf import hinf_norm_ss
from ..errors import InputError, SolverError
from ._plant import lower_lft, partition
from .loopshape import LoopConstraints
from .tunable import Block

__all__ = ["FeasibilityResult", "minimise_violation", "spectral_abscissa", "closed_loop_norm"]

_SHARPNESS = (10.0, 40.0, 150.0)
_REJECT = 1e6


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


def spectral_abscissa(parts: Sequence, block: Block, theta: np.ndarray) -> float:
    """Largest real part of the closed-loop poles of every plant closed by ``block(theta)``.

    Parameters
    ----------
    parts : sequence of Partition
        The plants, partitioned (:func:`gnc_slosh.synthesis._plant.partition`).
    block : tunable.Block
    theta : ndarray
        Block parameters.

    Returns
    -------
    float
        1/s; ``inf`` when the block's matrices are not finite or the loop is not well posed.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        mats = block.matrices(theta)
    if not all(np.all(np.isfinite(M)) for M in mats):
        return np.inf
    worst = -np.inf
    for p in parts:
        try:
            Acl = lower_lft(p, *mats)[0]
        except SolverError:   # not well posed: no closed loop
            return np.inf
        worst = max(worst, float(np.max(np.linalg.eigvals(Acl).real)))
    return worst


def minimise_violation(constraints: LoopConstraints, plants: Sequence[control.StateSpace],
                       starts: Sequence[np.ndarray], *, nmeas: int = 2, ncon: int = 1,
                       bounds: tuple[np.ndarray, np.ndarray] | None = None,
                       max_iter: int = 300, sharpness: Sequence[float] = _SHARPNESS,
                       refine: int = 4, stop_at: float | None = 0.0) -> FeasibilityResult:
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
    Sec. 11.4.1, phase I by the maximum infeasibility) with a stability barrier; each start
    ends at its last stable stage-end point, and the result is the start whose end point has
    the smallest exact :math:`\\max_i v_i` on the (refined) grid.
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

    def stable(th):
        return spectral_abscissa(parts, block, th) < 0.0

    def solve(th, stages):
        for beta in stages:
            def fun(x, beta=beta):
                v, dv = constraints.violations(x, derivative=True)
                if v.size == 0:
                    return 0.0, np.zeros(x.size)
                finite = np.isfinite(v)
                v = np.where(finite, v, _REJECT)
                m = float(v.max())
                e = np.exp(beta * (v - m))
                val = m + np.log(e.sum()) / beta
                grad = np.where(finite[None], np.nan_to_num(np.real(dv)), 0.0) @ e / e.sum()
                if not stable(x):
                    return _REJECT, grad
                return val, grad
            r = minimize(fun, th, jac=True, method="L-BFGS-B", bounds=box,
                         options={"maxiter": max_iter})
            if stable(r.x):
                th = r.x
        return th

    best = None
    for k, th in enumerate(starts):
        if not stable(th):
            continue
        if not (stop_at is not None and constraints.worst(th) <= stop_at
                and constraints.refine(th) == 0):   # (a feasible start is taken as it is)
            th = solve(th, sharpness)
        for _ in range(refine):   # exchange: violations between grid points join the grid
            if constraints.worst(th) > 0 or constraints.refine(th) == 0:
                break
            th = solve(th, sharpness[-1:])
        w = constraints.worst(th)   # both on the current (possibly refined) grid
        if best is None or w < constraints.worst(best[1]):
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
    return FeasibilityResult(theta=th, worst=constraints.worst(th), abscissa=a,
                             stable=bool(a < 0), start=k)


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
    Hamiltonian bisection of :func:`gnc_slosh._core.hinf.hinf_norm_ss`.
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
