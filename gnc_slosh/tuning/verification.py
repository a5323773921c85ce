r"""Verification of a scheduled controller against tuning requirements at every time.

The scheduled controller (gains and sections interpolated linearly in time) on the stacked
model of every trajectory time, margins by the engine of ``gnc-slosh margins``
(:func:`gnc_slosh.analysis.controller_margins`, exact delay), gain bands and crossovers
from its refined-grid responses; deficits by :func:`gnc_slosh.tuning.margin_deficits`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..analysis.loop import controller_margins
from ..analysis.margins import MarginStack, point_response
from .deficits import SCALES, margin_deficits

if TYPE_CHECKING:
    from ..description.controller import Controller
    from ..description.requirements import TuneRequirements
    from ..description.vehicle import Vehicle

__all__ = ["Verification", "verify", "verification_times"]


@dataclass(frozen=True, eq=False)
class Verification:
    """Requirement deficits at every trajectory time.

    Attributes
    ----------
    stack : MarginStack
        Margins of the scheduled controller at the trajectory times.
    deficits : dict of str to ndarray, shape (N,)
        Per requirement, by how much it is missed at each time (units in ``UNITS``;
        <= 0 met, ``inf`` where the closed loop is unstable).  Gain bands are named
        ``gain_band:<name or index>``.
    band_gain_db : dict of str to ndarray, shape (N,)
        Largest loop gain in each band, dB.
    crossover : tuple of ndarray
        Lowest and highest gain crossover at each time, rad/s (NaN: none).
    """

    stack: MarginStack
    deficits: dict
    band_gain_db: dict
    crossover: tuple

    @property
    def ok(self) -> np.ndarray:
        """Every requirement met, per time."""
        return np.logical_and.reduce([d <= 0 for d in self.deficits.values()])

    def normalised(self) -> np.ndarray:
        """Largest scaled deficit per time.

        Returns
        -------
        ndarray, shape (N,)
            Deficits divided by ``SCALES``, largest per time.
        """
        return np.max([d / SCALES[k.split(":")[0]] for k, d in self.deficits.items()], axis=0)

    def binding(self) -> tuple:
        """The binding requirement: the largest scaled deficit (the least slack one when every
        requirement is met).

        Returns
        -------
        tuple
            ``(requirement, time index, deficit)``.
        """
        best = (None, 0, -np.inf, -np.inf)
        unstable = bool(np.any(self.deficits["stability"] > 0))
        for k, d in self.deficits.items():
            if k == "stability" and not unstable:
                continue
            s = d / SCALES[k.split(":")[0]]
            i = int(np.argmax(s))
            if s[i] > best[3]:
                best = (k, i, float(d[i]), float(s[i]))
        return best[:3]



def verify(vehicle: Vehicle, ctrl: Controller, req: TuneRequirements,
           times: ArrayLike | None = None) -> Verification:
    """Check tuning requirements for a scheduled controller at every trajectory time.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle and its trajectory.
    ctrl : Controller
        The controller (:func:`gnc_slosh.description.load_controller`).
    req : TuneRequirements
        The requirements (:func:`gnc_slosh.description.requirements.load_requirements`).
    times : array_like, optional
        Verification times, s (default: the trajectory times).

    Returns
    -------
    Verification

    Notes
    -----
    Margins by :func:`gnc_slosh.analysis.controller_margins` (exact delay, the engine of
    ``gnc-slosh margins``); deficits by :func:`gnc_slosh.tuning.margin_deficits`;
    band gains are the peak of :math:`|L|` on the engine's refined grid in each band, the
    crossover deficit :math:`\\max(\\log_{10}(\\omega_{lo}/\\omega_1),
    \\log_{10}(\\omega_n/\\omega_{hi}))` decades.
    """
    stack = controller_margins(vehicle, ctrl, times)
    out = margin_deficits(req.margins, stack.closed_loop_stable, stack.gain_margin_upper_db,
                          stack.gain_margin_lower_db, stack.phase_margin_deg,
                          stack.disk_margin, stack.delay_margin)
    defined = np.isfinite(out["stability"])

    def d(x):   # (where the margins are undefined, every requirement fails)
        return np.where(defined, np.nan_to_num(x, nan=np.inf, neginf=-1e300), np.inf)

    gi, gw, _ = stack.gain_crossovers
    n = len(stack)
    lo_w = np.full(n, np.nan)
    hi_w = np.full(n, np.nan)
    for k in range(n):
        w = gw[gi == k]
        if w.size:
            lo_w[k], hi_w[k] = w.min(), w.max()
    if req.crossover is not None:
        a, b = req.crossover
        with np.errstate(invalid="ignore", divide="ignore"):
            dec = np.fmax(np.log10(a / lo_w), np.log10(hi_w / b))
        out["crossover"] = d(np.where(np.isnan(lo_w), np.inf, dec))
    bands = {}
    for j, band in enumerate(req.gain_bands):
        peak = np.full(n, np.nan)
        for k in range(n):
            w, L = point_response(stack, k)
            sel = (w >= band.omega_min) & (w <= band.omega_max)
            if sel.any():
                peak[k] = 20 * np.log10(np.max(np.abs(L[sel])))
        key = band.name or str(j)
        bands[key] = peak
        out[f"gain_band:{key}"] = d(peak - band.max_gain_db)
    return Verification(stack=stack, deficits=out, band_gain_db=bands, crossover=(lo_w, hi_w))




def verification_times(traj: np.ndarray, step: float) -> np.ndarray:
    """The trajectory times, and with ``step > 0`` a grid of that step between them.

    Parameters
    ----------
    traj : ndarray
        Trajectory times, s.
    step : float
        Grid step, s (<= 0: none).

    Returns
    -------
    ndarray
        Sorted unique times, s (rounded to 1e-9 s).
    """
    if not step > 0:
        return traj
    n = int(math.floor((traj[-1] - traj[0]) / step + 1e-9))
    grid = traj[0] + step * np.arange(n + 1)
    return np.unique(np.round(np.concatenate([traj, grid]), 9))

