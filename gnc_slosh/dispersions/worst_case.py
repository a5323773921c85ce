r"""Worst case over the parameter box: local search from the worst samples, box corners, and
the parameter value at which a slosh mode's phase verdict flips.

A search finds *a* bad vehicle, not *the* worst: the margin it reports is an upper bound on the
worst margin over the box, not a guarantee (the margins are not convex in the parameters; a
narrow bad region between samples and starts can be missed).  A certified bound needs a
structured-singular-value or interval method (MATLAB ``wcdiskmargin``), out of scope here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from .._compare import ArrayEq
from ..errors import InputError
from .engine import DispersionResult
from .evaluate import MARGINS, Context, evaluate_samples, make_context

__all__ = ["WorstCase", "worst_case", "verdict_boundary", "nominal_values"]

#: Value assigned to the objective of an unstable closed loop (below every margin).
UNSTABLE = -1.0


def _objective_values(res, margin):
    """(S,) worst value over the times of ``margin`` in the "smaller is worse" sense."""
    a = res[margin]
    if margin == "gain_margin_lower":       # ratio < 1, larger is worse: use 1/ratio
        with np.errstate(divide="ignore"):
            a = 1.0 / a
    a = np.where(res["closed_loop_stable"], a, np.nan)
    worst = np.nanmin(np.where(np.isnan(a), np.inf, a), axis=1)
    unstable = ~res["closed_loop_stable"].all(axis=1) | (res["reason"] != "")
    return np.where(unstable, UNSTABLE, worst)


def nominal_values(ctx: Context) -> np.ndarray:
    """The sample of the nominal vehicle where it is one (1 for a scale, 0 for an offset);
    the controller's own servo damping and delay; the box midpoint for a slosh damping
    ratio (whose nominal varies along the flight).

    Parameters
    ----------
    ctx : Context
        Of the run (:func:`gnc_slosh.dispersions.evaluate.make_context`).

    Returns
    -------
    ndarray, shape (d,)
        One value per parameter of ``ctx.spec``, in its units (columns ``spec.names``).
    """
    out: list[float] = []
    for p in ctx.spec.parameters:
        if p.kind != "value":
            x = p.nominal
        elif p.pattern == "controller.delay":
            x = ctx.controller.delay
        elif p.pattern == "actuator.damping_ratio":
            # bind() checked it
            x = ctx.controller.actuator.damping_ratio  # type: ignore[union-attr, assignment]
        else:
            x = 0.5 * (p.lo + p.hi)
        out.append(x)
    return np.array(out)


@dataclass(frozen=True, eq=False)
class WorstCase(ArrayEq):
    """The worst vehicle found for one margin.

    Attributes
    ----------
    margin : str
        Margin minimised (the lower gain margin as 1/ratio).
    value : float
        Its worst value over ``times`` (``-1``: closed loop unstable); an upper bound on
        the worst over the box, not a guarantee.
    parameters : ndarray, (d,)
        The parameter vector found (columns ``names``).
    names : tuple of str
    time : float
        Flight time where it is reached, s.
    margins : dict of str -> float
        Every margin of that vehicle at that time (SI; NaN where unstable).
    start : str
        Where the best search started (``"sample <i>"`` or ``"corner"``).
    evaluations : int
        Vehicles evaluated.
    """

    margin: str
    value: float
    parameters: np.ndarray
    names: tuple[str, ...]
    time: float
    margins: dict
    start: str
    evaluations: int


def worst_case(ctx: Context, result: DispersionResult, *, margin: str = "disk_margin",
               n_starts: int = 3, n_times: int = 2, corners: bool | None = None,
               max_evaluations: int = 150,
               xtol: float = 1e-3,
               progress: Callable[[int, int], None] | None = None) -> WorstCase:
    r"""Bounded local search for the vehicle of smallest ``margin``.

    Parameters
    ----------
    ctx : Context
        Of the run (:func:`gnc_slosh.dispersions.evaluate.make_context`).
    result : DispersionResult
        The samples: the ``n_starts`` worst start the searches; the ``n_times`` times where
        the worst sample values occur are the times searched.
    margin : str
        One of :data:`gnc_slosh.dispersions.evaluate.MARGINS`.
    n_starts : int
        Number of searches, started from the worst samples.
    n_times : int
        Number of flight times searched (those of the worst sample values).
    corners : bool, optional
        Also evaluate the :math:`2^d` box corners (default: when ``d <= 6``).
    max_evaluations : int
        Per start.
    xtol : float
        Tolerance of the search in normalised box coordinates.
    progress : callable, optional
        Called as ``progress(evaluated, planned)`` after every evaluation: the vehicles
        evaluated so far and the planned number (corners, ``n_starts`` searches of at most
        about ``max_evaluations`` each, the final check; Powell may exceed its budget by a
        line search, and a search that starts unstable ends at once).

    Returns
    -------
    WorstCase
        The worst vehicle found, its margins and where it was found.

    Notes
    -----
    Powell's derivative-free method with bounds (``scipy.optimize.minimize(method="Powell",
    bounds=...)``) on the box normalised to :math:`[0, 1]^d`, minimising the worst value over
    the searched times; an unstable closed loop scores :data:`UNSTABLE`.  The result is an
    upper bound on the worst-case margin over the box (see the module docstring).
    """
    from scipy.optimize import minimize

    if margin not in MARGINS:
        raise InputError("worst_case", "margin", margin, f"must be one of {', '.join(MARGINS)}")
    spec = ctx.spec
    d = len(spec.parameters)
    lo, hi = spec.lo, spec.hi
    width = np.where(hi > lo, hi - lo, 1.0)
    valid = result.valid
    if not valid.any():
        raise InputError("worst_case", "result", "no physical sample", "nothing to start from")
    per_t = {k: getattr(result, k) for k in MARGINS + ("closed_loop_stable",)}
    per_t["reason"] = result.reason
    # worst sample values per time (stable points), to choose the times
    a = per_t[margin] if margin != "gain_margin_lower" else 1.0 / per_t[margin]
    a = np.where(per_t["closed_loop_stable"] & valid[:, None], a, np.nan)
    a = np.where(np.isnan(a), np.inf, a)
    unst_t = (~per_t["closed_loop_stable"] & valid[:, None]).sum(axis=0)
    key_t = np.where(unst_t > 0, -unst_t.astype(float) - 1e6, a.min(axis=0))
    t_idx = np.sort(np.argsort(key_t, kind="stable")[:max(1, n_times)])
    sub = make_context(ctx.vehicle, ctx.controller, spec, ctx.times[t_idx])
    count = [0]
    if corners is None:
        corners = d <= 6
    planned = ((2 ** d if corners else 0) + (min(n_starts, len(result)) + corners)
               * (max_evaluations + 1) + 1)

    def evaluate(x, context=sub):          # x: (S, d) in parameter units
        r = evaluate_samples(context, x)
        count[0] += x.shape[0]
        if progress is not None:
            progress(count[0], max(planned, count[0]))
        return r

    def fun(v):
        x = lo + np.clip(v, 0, 1) * (hi - lo)
        return float(_objective_values(evaluate(x[None]), margin)[0])

    obj = _objective_values(per_t, margin)
    obj = np.where(valid, obj, np.inf)
    starts = [(f"sample {i}", (result.values[i] - lo) / width)
              for i in np.argsort(obj, kind="stable")[:n_starts]]
    best = (np.inf, None, "")
    if corners:
        grid = np.array(np.meshgrid(*[[0.0, 1.0]] * d, indexing="ij")).reshape(d, -1).T
        vals = _objective_values(evaluate(lo + grid * (hi - lo)), margin)
        k = int(np.argmin(vals))
        best = (float(vals[k]), grid[k], "corner")
        starts.append(("corner", grid[k]))
    for label, v0 in starts:
        f0 = fun(v0)
        if f0 < best[0]:
            best = (f0, np.clip(v0, 0, 1), label)
        if f0 == UNSTABLE:
            continue
        r = minimize(fun, np.clip(v0, 0, 1), method="Powell", bounds=[(0.0, 1.0)] * d,
                     options=dict(xtol=xtol, ftol=1e-6, maxfev=max_evaluations))
        if r.fun < best[0]:
            best = (float(r.fun), np.clip(r.x, 0, 1), label)
    x = lo + best[1] * (hi - lo)
    res = evaluate(x[None], make_context(ctx.vehicle, ctx.controller, spec, ctx.times))
    a = res[margin][0] if margin != "gain_margin_lower" else 1.0 / res[margin][0]
    a = np.where(res["closed_loop_stable"][0], a, -np.inf)
    k = int(np.nanargmin(np.where(np.isnan(a), np.inf, a)))
    full = float(_objective_values(res, margin)[0])
    return WorstCase(margin=margin, value=min(best[0], full), parameters=x,
                     names=spec.names, time=float(ctx.times[k]),
                     margins={f: float(res[f][0, k]) for f in MARGINS}
                     | {"closed_loop_stable": bool(res["closed_loop_stable"][0, k])},
                     start=best[2], evaluations=count[0])


def verdict_boundary(ctx: Context, parameter: str, time: float, mode: str, *,
                     actuator: str = "tvc", bracket: tuple[float, float] | None = None,
                     base: ArrayLike | None = None, rtol: float = 1e-9) -> float:
    r"""Value of one parameter at which a slosh mode's coupled phase verdict flips.

    Parameters
    ----------
    ctx : Context
        Of the run (:func:`gnc_slosh.dispersions.evaluate.make_context`).
    parameter : str
        A target of ``ctx.spec`` (the others held at ``base``, default
        :func:`nominal_values`).
    time : float
        Flight time, s.
    mode : str
        Slosh mode name (``"<tank>_<k>"``).
    actuator : {"tvc", "fin"}
        The actuator whose :math:`\\theta/\\delta` zero defines the verdict.
    bracket : (float, float), optional
        Values with opposite verdicts (default: the parameter's box).
    base : array_like, shape (d,), optional
        Values of all the parameters, the searched one replaced (default
        :func:`nominal_values`).
    rtol : float
        Relative tolerance on the value (``scipy.optimize.brentq`` ``rtol``).

    Returns
    -------
    float
        The value of ``parameter`` (in its units) where the verdict changes.

    Raises
    ------
    InputError
        Unknown parameter, mode or actuator; a bracket without a sign change.

    Notes
    -----
    Root of the continuous indicator :math:`\mathrm{sign}(\mu)\,\mathrm{Im}(r)` (positive iff
    phase unstable; :func:`gnc_slosh.analysis.danger_zone.frozen_time_analysis`) by Brent's
    method.
    """
    from scipy.optimize import brentq

    spec = ctx.spec
    if parameter not in spec.names:
        raise InputError("verdict_boundary", "parameter", parameter,
                         f"not dispersed (have: {', '.join(spec.names)})")
    if mode not in ctx.props.slosh_names:
        raise InputError("verdict_boundary", "mode", mode,
                         f"no such slosh mode (have: {', '.join(ctx.props.slosh_names)})")
    if actuator not in ctx.actuators:
        raise InputError("verdict_boundary", "actuator", actuator,
                         f"must be one of {', '.join(ctx.actuators)}")
    j = spec.names.index(parameter)
    a_i, s_i = ctx.actuators.index(actuator), ctx.props.slosh_names.index(mode)
    sub = make_context(ctx.vehicle, ctx.controller, spec, [time])
    x0 = nominal_values(ctx) if base is None else np.asarray(base, float)

    def ind(val):
        x = x0.copy()
        x[j] = val
        r = evaluate_samples(sub, x[None], keep_analysis=True)
        return float(r["ind_coupled"][0, 0, a_i, s_i])

    a, b = bracket if bracket is not None else (spec.parameters[j].lo, spec.parameters[j].hi)
    fa, fb = ind(a), ind(b)
    if not (np.isfinite(fa) and np.isfinite(fb)) or fa * fb > 0:
        raise InputError("verdict_boundary", "bracket", (a, b),
                         f"the verdict of {mode} does not change between them "
                         f"(indicators {fa:.3g}, {fb:.3g})")
    return float(brentq(ind, a, b, rtol=rtol, xtol=1e-15))
