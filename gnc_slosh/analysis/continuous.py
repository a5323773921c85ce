r"""Verification of a scheduled controller between samples: adaptive refinement in time.

A check at fixed times says nothing about the loop between them: the bundled expendable
tuned controller of issue 28 is closed-loop unstable over 4.5525-4.7220 s, between two
points of its 0.25 s verification grid.  :func:`continuous_margins` starts from a set of
times (the trajectory times and a grid) and bisects every interval between neighbouring
samples until, between every two neighbours,

* the closed-loop verdict of the margin engine is the same (else the change is located by
  bisection to ``Resolution.time_s``);
* every closed-loop pole, followed from one sample to the next (each pole of one sample
  matched to the nearest of the next, a one-to-one greedy match,
  :func:`gnc_slosh.analysis._continuation._greedy_min`), changes its real part by less
  than ``Resolution.pole`` times its distance to the imaginary axis (where two poles are
  closer than their motion the match may swap them: it then compares two real parts that
  differ by less than their distance, and the test stays about as strict);
* every margin changes by less than its resolution (upper and lower gain margin
  ``gain_db``, phase margin ``phase_deg``, delay margin ``delay_rel`` relative, disk
  margin ``disk``), and so does the largest :math:`|L|` in each requested frequency band
  (``band_db``; each sample's band maximum refined in frequency to ``FREQ_RTOL``,
  :func:`~gnc_slosh.analysis.band_peaks.band_peaks_db`) and the lowest and highest gain
  crossover (``crossover_dec`` decades);
* the numbers of gain and phase crossovers are the same (no crossing appears or vanishes).

An interval shorter than ``2 time_s`` is not split: where it still fails a test it is
reported (:attr:`ContinuousMargins.jumps`: a margin that jumps, a crossing that appears,
a verdict change, located to ``time_s``).

What it guarantees, and on which assumption
-------------------------------------------
The plant (frozen-time properties) and the controller (gains and sections interpolated
linearly in time) are smooth between the trajectory nodes and the design points, so that
between two accepted neighbours the real part of a followed pole does not leave the band
spanned by its two end values widened by its change (less than ``pole`` times its distance
to the axis), and a margin does not leave the band spanned by its two end values widened by
its resolution.  Under that assumption no closed-loop pole crosses the imaginary axis
between accepted neighbours, and every margin between them is known to its resolution.  A
pole crossing is a sign change of a real part: where the verdict changes between two
samples the change is bracketed by bisection to ``time_s``.  Nothing is assumed of an
interval listed in ``jumps`` beyond its two end samples.  The closed-loop poles are those of
the loop with the delay replaced by cascaded (6, 6) Padé sections, one per 4 rad of delay
phase at the largest gain crossover of the starting samples (phase error below 1e-5 rad
there, Baker & Graves-Morris 1996, Sec. 1.2); the verdict itself is the margin engine's
(exact delay).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import conventions as cv
from .._core._threads import stacked
from .._core.linalg.delay import pade_matrices
from .._core.pitch.interconnect import series_chain
from ..errors import InputError
from ._continuation import _greedy_min
from .band_peaks import FREQ_RTOL, band_peaks_db
from .loop import controller_loop, stacked_loop_margins
from .margins import MarginStack, _merge_stacks

if TYPE_CHECKING:
    from ..description.controller import Controller
    from ..description.vehicle import Vehicle

__all__ = ["Resolution", "ContinuousMargins", "continuous_margins", "band_peaks_db",
           "crossover_range", "nodes", "spans"]

#: Delay phase, rad, that one (6, 6) Padé section of the pole computation represents.
_PADE_X = 4.0


@dataclass(frozen=True)
class Resolution:
    """What "known between samples" means: the largest change between accepted neighbours.

    Attributes
    ----------
    gain_db : float
        Upper and lower gain margin, dB.
    phase_deg : float
        Phase margin, deg.
    delay_rel : float
        Delay margin, relative.
    disk : float
        Disk margin (alpha).
    band_db : float
        Largest :math:`|L|` in a frequency band, dB (its change between neighbours; each
        sample's value is refined in frequency to ``FREQ_RTOL`` relative,
        :func:`~gnc_slosh.analysis.band_peaks.band_peaks_db`).
    crossover_dec : float
        Lowest and highest gain crossover, decades.
    pole : float
        The real part of a pole changes by less than this fraction of its distance to the
        imaginary axis.
    gain_cap_db : float
        Gain margins beyond it (either sign) compare equal, and a phase crossing where
        :math:`|L|` is more than this far from 0 dB is not counted (it sets no gain margin
        within the cap; crossings at :math:`|L| \approx 10^{-14}` come and go with rounding).
    time_s : float
        Shortest interval split, s (the location of a jump or a verdict change).
    max_samples : int
        Refinement stops at this many samples (``ContinuousMargins.complete`` is False).
    """

    gain_db: float = 0.05
    phase_deg: float = 0.1
    delay_rel: float = 0.01
    disk: float = 0.005
    band_db: float = 0.05
    crossover_dec: float = 0.005
    pole: float = 0.5
    gain_cap_db: float = 40.0
    time_s: float = 5e-4
    max_samples: int = 40000

    def text(self) -> str:
        """The resolution in words.

        Returns
        -------
        str
        """
        return (f"{self.gain_db:g} dB / {self.phase_deg:g} deg / {100 * self.delay_rel:g} % "
                f"of the delay margin / {self.disk:g} of the disk margin; band gains to "
                f"{self.band_db:g} dB between samples (each sample's band maximum refined in "
                f"frequency to {FREQ_RTOL:g} relative), crossovers to {self.crossover_dec:g} "
                "decades; the real "
                f"parts of the poles change by less than {self.pole:g} of their distance to "
                "the imaginary axis; "
                f"jumps and verdict changes located to {1e3 * self.time_s:g} ms")


@dataclass(frozen=True, eq=False)
class ContinuousMargins:
    """Margins at the samples of an adaptive refinement in time.

    Attributes
    ----------
    stack : MarginStack
        Margins at every sample, times increasing (``stack.times``).
    band_peak_db : ndarray, shape (n_bands, N)
        Largest :math:`|L|` in each band at each sample, dB (NaN: band outside the grid).
    crossover : tuple of ndarray
        Lowest and highest gain crossover at each sample, rad/s (NaN: none).
    abscissa : ndarray, shape (N,)
        Largest real part of the closed-loop poles (Padé delay) at each sample, 1/s.
    resolution : Resolution
    jumps : tuple of tuple
        ``(t_a, t_b, what)`` of the intervals shorter than ``2 resolution.time_s`` that still
        fail a test (``what``: ``"stability"``, ``"poles"``, ``"crossings"`` or the margin).
    rounds : int
        Bisection rounds.
    complete : bool
        Every interval accepted or a jump (False: ``max_samples`` reached first).
    base_times : ndarray
        The starting samples, s.
    """

    stack: MarginStack
    band_peak_db: np.ndarray
    crossover: tuple
    abscissa: np.ndarray
    resolution: Resolution
    jumps: tuple
    rounds: int
    complete: bool
    base_times: np.ndarray = field(repr=False)

    @property
    def times(self) -> np.ndarray:
        """Sample times, s."""
        return np.asarray(self.stack.times)

    def unstable_spans(self) -> list[tuple[float, float]]:
        """Runs of consecutive unstable samples.

        Returns
        -------
        list of (float, float)
            First and last unstable sample of each run, s (each end located to
            ``resolution.time_s``).
        """
        return spans(self.times, ~np.asarray(self.stack.closed_loop_stable, bool))

    def summary(self) -> str:
        """The result and its resolution in one sentence.

        Returns
        -------
        str
        """
        n = len(self.stack)
        head = (f"{n} samples ({self.base_times.size} given, {n - self.base_times.size} "
                f"added in {self.rounds} bisection rounds)")
        un = self.unstable_spans()
        if un:
            poles = "closed loop unstable over " + ", ".join(
                f"{a:.4f}-{b:.4f} s" for a, b in un[:4]) + (" ..." if len(un) > 4 else "")
        else:
            poles = "no closed-loop pole crosses the imaginary axis"
        fast = sum(j[2] == "poles" for j in self.jumps)
        if fast:
            poles += (f" (except possibly inside {fast} interval(s) shorter than "
                      f"{2e3 * self.resolution.time_s:g} ms where a pole's real part moves "
                      "faster than the test allows; stable at both ends)")
        if not self.complete:
            poles += " between the samples reached"
        jumps = [j for j in self.jumps if j[2] != "stability"]
        tail = "" if not jumps else (
            f"; {len(jumps)} jump(s) located to {1e3 * self.resolution.time_s:g} ms, known at "
            "their ends only (" + ", ".join(f"{j[2]} at {j[0]:.4f} s" for j in jumps[:3])
            + (" ..." if len(jumps) > 3 else "") + ")")
        if not self.complete:
            tail += f"; refinement stopped at {self.resolution.max_samples} samples"
        return (f"every margin known to {self.resolution.text()} between samples; {poles}; "
                f"{head}{tail}")


def spans(t: np.ndarray, bad: np.ndarray) -> list[tuple[float, float]]:
    """First and last time of each run of consecutive ``True`` in ``bad``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times, s, increasing.
    bad : ndarray of bool, shape (N,)

    Returns
    -------
    list of (float, float)
    """
    b = np.r_[False, np.asarray(bad, bool), False].astype(np.int8)
    d = np.diff(b)
    return [(float(t[i]), float(t[j - 1])) for i, j in zip(np.flatnonzero(d == 1),
                                                          np.flatnonzero(d == -1))]


def nodes(vehicle: Vehicle, ctrl: Controller, t_first: float, t_last: float) -> np.ndarray:
    """The times where the interpolated plant or controller may have a kink: trajectory
    rows and controller breakpoints (gains, scheduled sections) within ``[t_first,
    t_last]``.

    Parameters
    ----------
    vehicle : Vehicle
    ctrl : Controller
    t_first, t_last : float
        The span, s.

    Returns
    -------
    ndarray
        Sorted unique times, s.
    """
    parts = [np.asarray(vehicle.trajectory.t, float), np.asarray(ctrl.gains.time, float)]
    parts += [np.asarray(f.time, float).ravel() for f in ctrl.filters if f.time is not None]
    t = np.unique(np.concatenate(parts))
    return t[(t >= t_first) & (t <= t_last)]


def crossover_range(stack: MarginStack) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest gain crossover of every loop.

    Parameters
    ----------
    stack : MarginStack

    Returns
    -------
    tuple of ndarray, shape (N,)
        rad/s; NaN where a loop has none.
    """
    gi, gw, _ = stack.gain_crossovers
    n = len(stack)
    lo, hi = np.full(n, np.inf), np.full(n, -np.inf)
    np.minimum.at(lo, gi, gw)
    np.maximum.at(hi, gi, gw)
    return np.where(np.isinf(lo), np.nan, lo), np.where(np.isinf(hi), np.nan, hi)


def _counts(stack, cap_db):
    n = len(stack)
    pi, _, pl = stack.phase_crossovers
    with np.errstate(divide="ignore"):
        near = np.abs(20 * np.log10(np.abs(pl))) <= cap_db
    return (np.bincount(stack.gain_crossovers[0], minlength=n),
            np.bincount(pi[near], minlength=n))


def _poles(loop, sections):
    """Closed-loop poles of every loop (delay as ``sections`` Padé sections): a list of one
    (k, n) array per loop group and the flat indices of its loops."""
    out = []
    for g in loop.groups:
        A, B, C, D = series_chain(list(g.factors))
        if sections and loop.delay > 0:
            P = pade_matrices(np.full(len(g.index), loop.delay / sections), 6)
            A, B, C, D = series_chain([(A, B, C, D)] + [P] * sections)
        d = 1.0 + D[:, 0, 0]
        Acl = A - B @ C / np.where(d == 0, np.nan, d)[:, None, None]
        # a state nothing depends on (zero column of A and C: its eigenvalue is exactly 0,
        # feedback cannot move it, the engine leaves it out) is deleted: with a zero column
        # the matrix is block-triangular and the other eigenvalues are those of the rest
        dec = np.all(A == 0, axis=1) & (C[:, 0, :] == 0)
        bad = ~np.isfinite(Acl).all(axis=(1, 2))
        Acl[bad] = 0.0
        pattern, which = np.unique(dec, axis=0, return_inverse=True)
        for p, keep in enumerate(~pattern):
            rows = np.flatnonzero(which.ravel() == p)
            ev = stacked(np.linalg.eigvals, Acl[rows][:, keep][:, :, keep])
            ev[bad[rows]] = np.nan
            out.append((g.index[rows], ev))
    return out


@dataclass
class _Samples:
    """Per-sample quantities of one evaluation, in the order of ``t``."""

    t: np.ndarray
    stack: MarginStack
    peak: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    n_gc: np.ndarray
    n_pc: np.ndarray
    poles: list          # one 1-D complex array per sample
    sections: int = 0    # Pade sections of the poles


def _evaluate(vehicle, ctrl, t, bands, break_at, sections, keep_response, cap_db):
    loop = controller_loop(vehicle, ctrl, t, break_at=break_at)
    need = keep_response or len(bands) > 0
    st = stacked_loop_margins(loop, keep_response=need)
    peak = band_peaks_db(st, bands)
    if need and not keep_response:
        st = replace(st, response=None, frequency_response=None)
    lo, hi = crossover_range(st)
    ngc, npc = _counts(st, cap_db)
    if sections is None:   # from the largest crossover of these (the starting) samples
        wb = float(np.nanmax(np.r_[hi, 1.0]))
        sections = int(max(1, math.ceil(ctrl.delay * wb / _PADE_X))) if ctrl.delay > 0 else 0
    poles: list = [None] * len(t)
    for idx, ev in _poles(loop, sections):
        for r, k in enumerate(idx):
            poles[k] = ev[r]
    return _Samples(np.asarray(t, float), st, peak, lo, hi, ngc, npc, poles, sections)


def _merge(a: _Samples, b: _Samples) -> _Samples:
    t = np.concatenate([a.t, b.t])
    order = np.argsort(t, kind="stable")
    pos = np.empty(t.size, np.int64)
    pos[order] = np.arange(t.size)
    na = a.t.size
    st = _merge_stacks([(pos[:na], a.stack), (pos[na:], b.stack)], t.size, a.stack.skew,
                       t[order])
    peak, lo, hi, ngc, npc = (np.concatenate([x, y], axis=-1)[..., order] for x, y in
                              ((a.peak, b.peak), (a.lo, b.lo), (a.hi, b.hi), (a.n_gc, b.n_gc),
                               (a.n_pc, b.n_pc)))
    poles = a.poles + b.poles
    return _Samples(t[order], st, peak, lo, hi, ngc, npc, [poles[k] for k in order],
                    a.sections)


def _differ(x, y, tol):
    """Neighbour values differ by more than ``tol`` (NaN equals NaN, inf equals inf)."""
    with np.errstate(invalid="ignore"):
        both = np.isfinite(x) & np.isfinite(y)
        same = (x == y) | (np.isnan(x) & np.isnan(y))
        return np.where(both, np.abs(x - y) > tol, ~same)


def _pole_flags(poles, res, stable):
    """Intervals where a followed pole's real part changes by more than ``res.pole`` times its
    distance to the imaginary axis."""
    n = len(poles)
    flag = np.zeros(n - 1, bool)
    size = np.array([p.size for p in poles])
    for m in np.unique(size):
        k = np.flatnonzero((size[:-1] == m) & (size[1:] == m) & stable[:-1] & stable[1:])
        if k.size == 0 or m == 0:
            continue
        pa = np.stack([poles[i] for i in k])
        pb = np.stack([poles[i + 1] for i in k])
        cost = np.abs(pa[:, :, None] - pb[:, None, :])
        cost = np.where(np.isfinite(cost), cost, np.inf)
        idx = _greedy_min(cost)
        q = np.take_along_axis(pb, idx, axis=1)
        move = np.abs(q - pa)
        axis = np.minimum(-pa.real, -q.real)
        tiny = move <= 1e-9 * np.maximum(np.abs(pa), 1.0)
        real = np.abs(q.real - pa.real)
        bad = ~tiny & (real > res.pole * axis)
        flag[k] = np.any(bad | ~np.isfinite(move), axis=1)
    return flag


def _flags(S: _Samples, res: Resolution):
    """Per interval between neighbours: the name of the first failed test, or ''."""
    st = S.stack
    stable = np.asarray(st.closed_loop_stable, bool)
    both = stable[:-1] & stable[1:]
    why = np.full(S.t.size - 1, "", dtype=object)

    def mark(bad, name):
        sel = bad & (why == "")
        why[sel] = name

    mark(stable[:-1] != stable[1:], "stability")

    def nb(x, tol, name):
        x = np.asarray(x, float)
        mark(both & _differ(x[:-1], x[1:], tol), name)

    mark(both & ((S.n_gc[:-1] != S.n_gc[1:]) | (S.n_pc[:-1] != S.n_pc[1:])), "crossings")
    cap = res.gain_cap_db
    nb(np.clip(st.gain_margin_upper_db, -cap, cap), res.gain_db, "gain_margin_upper")
    nb(np.clip(st.gain_margin_lower_db, -cap, cap), res.gain_db, "gain_margin_lower")
    nb(st.phase_margin_deg, res.phase_deg, "phase_margin")
    nb(st.disk_margin, res.disk, "disk_margin")
    with np.errstate(divide="ignore", invalid="ignore"):
        nb(np.log(np.asarray(st.delay_margin, float)), math.log1p(res.delay_rel),
           "delay_margin")
        nb(np.log10(S.lo), res.crossover_dec, "crossover")
        nb(np.log10(S.hi), res.crossover_dec, "crossover")
    for j in range(S.peak.shape[0]):
        nb(S.peak[j], res.band_db, f"gain_band:{j}")
    mark(_pole_flags(S.poles, res, stable), "poles")
    return why


def continuous_margins(vehicle: Vehicle, ctrl: Controller, times: ArrayLike | None = None, *,
                       bands: ArrayLike = (), resolution: Resolution | None = None,
                       break_at: str = cv.DELTA_TVC,
                       keep_response: bool = False) -> ContinuousMargins:
    r"""Margins of a controller along the trajectory, refined in time to a stated resolution.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle and its trajectory.
    ctrl : Controller
        The (scheduled) controller.
    times : array_like, optional
        Starting samples, s (default: the trajectory times); refinement stays between the
        first and the last.  The trajectory rows and the controller's breakpoints between
        them are always samples (:func:`nodes`: between two of them the plant and the
        controller are interpolated smoothly, the assumption of the guarantee).
    bands : array_like, shape (n_bands, 2), optional
        Frequency bands ``(omega_min, omega_max)``, rad/s, whose largest :math:`|L|` is
        followed too (gain-stabilisation limits).
    resolution : Resolution, optional
        Default :class:`Resolution` ``()`` (0.05 dB / 0.1 deg, 0.5 ms).
    break_at : str
        As in :func:`gnc_slosh.analysis.controller_margins`.
    keep_response : bool
        Keep the refined-grid responses of every sample (for Nichols charts).

    Returns
    -------
    ContinuousMargins

    Notes
    -----
    Each round evaluates the midpoints of the intervals that fail a test of the module
    docstring, all in one stacked pass of the margin engine
    (:func:`gnc_slosh.analysis.loop.stacked_loop_margins`) and one stacked eigenvalue
    computation of the closed loops :math:`A_{cl} = A - BC/(1 + D)` (delay as Padé
    sections); an interval of length :math:`h` is split while :math:`h \ge 2\,t_{res}`, so
    at most :math:`\lceil\log_2(h_0/t_{res})\rceil` rounds run.  The guarantee and its
    assumption are in the module docstring.
    """
    res = Resolution() if resolution is None else resolution
    t0 = np.unique(np.asarray(vehicle.trajectory.t if times is None else times,
                              float).ravel())
    if t0.size == 0 or not np.isfinite(t0).all():
        raise InputError("continuous_margins", "times", t0.tolist(),
                         "needs at least one finite starting sample, s")
    t0 = np.union1d(t0, nodes(vehicle, ctrl, t0[0], t0[-1]))
    b = np.asarray(bands, float).reshape(-1, 2)
    first = _evaluate(vehicle, ctrl, t0, b, break_at, None, keep_response, res.gain_cap_db)
    S, rounds, complete = first, 0, True
    while True:
        why = _flags(S, res)
        h = np.diff(S.t)
        split = (why != "") & (h >= 2 * res.time_s)
        if not split.any():
            break
        if S.t.size + int(split.sum()) > res.max_samples:
            complete = False
            break
        mid = 0.5 * (S.t[:-1][split] + S.t[1:][split])
        S = _merge(S, _evaluate(vehicle, ctrl, mid, b, break_at, S.sections, keep_response,
                                res.gain_cap_db))
        rounds += 1
    why = _flags(S, res)
    jumps = tuple((float(S.t[k]), float(S.t[k + 1]), str(why[k]))
                  for k in np.flatnonzero(why != ""))
    return ContinuousMargins(stack=S.stack, band_peak_db=S.peak, crossover=(S.lo, S.hi),
                             abscissa=np.array([np.nanmax(p.real) if p.size else -np.inf
                                                for p in S.poles]),
                             resolution=res, jumps=jumps, rounds=rounds, complete=complete,
                             base_times=t0)
