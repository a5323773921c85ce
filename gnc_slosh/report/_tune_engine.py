r"""The design iteration of ``gnc-slosh tune``: design at design points, verify along the whole
trajectory, add the worst time of each run of failing times, repeat.

Design (:func:`gnc_slosh.synthesis.schedule.design_point`): at each design time, the
structured H-infinity problem of :mod:`gnc_slosh.synthesis.schedule` (disk-margin and
complementary-sensitivity objective) over the point and the points halfway to its
neighbouring design times, with the requirements as hard constraints
(:class:`gnc_slosh.synthesis.loopshape.LoopConstraints`: the Nichols exclusion region, the
gain-stabilised bands and the crossover range, tightened by the design margins); the penalty
factor grows tenfold (at most twice) while a constraint is still violated on the grid or
between its points (:meth:`~gnc_slosh.synthesis.loopshape.LoopConstraints.refine`).  With
gain-stabilised bands, or when that design misses the constraints, a phase-1 search
(:func:`gnc_slosh.synthesis.feasibility.minimise_violation`, from the nearest design and from
notched PD starts, :func:`gnc_slosh.synthesis.schedule.initial_notched`) finds a stabilising
controller that meets them first; it starts the design, and is kept when the design leaves
the feasible set.

Verification (:func:`verify`): the scheduled controller (gains and sections interpolated
linearly in time) on the stacked model of every trajectory time, margins by the engine of
``gnc-slosh margins`` (:func:`gnc_slosh.analysis.loop.controller_margins`, exact delay), gain
bands and crossovers from its refined-grid responses.  With a ``[dispersions]`` table, the
dispersed samples are verified too (:mod:`gnc_slosh.report._tune_dispersed`).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..analysis.loop import controller_margins
from ..analysis.margins import MarginStack, point_response
from ..description.controller import Controller
from ..errors import InputError, SolverError
from ..models.stack import pitch_plane_models
from ..properties import frozen_time_properties
from ..synthesis.loopshape import LoopConstraints, NicholsRegion
from ..synthesis.feasibility import closed_loop_norm, minimise_violation
from ..synthesis.schedule import (attitude_block, attitude_design_plant, design_point,
                                  initial_notched, initial_pd, scheduled_controller,
                                  section_bounds)
from ..synthesis.weights import complementary_weight

if TYPE_CHECKING:
    from ._tune_dispersed import DispersedVerification

__all__ = ["Verification", "TuneResult", "verify", "tune"]

#: Scales that make the deficits of different requirements comparable (what "1" means).
SCALES = {"stability": 1.0, "gain_margin_upper": 6.0, "gain_margin_lower": 6.0,
          "phase_margin": 30.0, "disk_margin": 0.1, "delay_margin": 0.01,
          "crossover": 0.3, "gain_band": 6.0}
#: Units of the deficits, for the report.
UNITS = {"stability": "", "gain_margin_upper": "dB", "gain_margin_lower": "dB",
         "phase_margin": "deg", "disk_margin": "", "delay_margin": "s",
         "crossover": "decades", "gain_band": "dB"}
#: Auto refinement stops after this many verifications without progress.
_STALL = 3
#: Auto refinement adds at most this many design points per verification (one per run of
#: consecutive failing times).
_BATCH = 4
#: A design point that itself fails the verification is designed again (from its neighbours)
#: at most this many times.
_REDO = 2


@dataclass(frozen=True, eq=False)
class Verification:
    """Requirement deficits at every trajectory time.

    Attributes
    ----------
    stack : MarginStack
        Margins of the scheduled controller at the trajectory times.
    deficits : dict of str to ndarray, shape (N,)
        Per requirement, by how much it is missed at each time (units in :data:`UNITS`;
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
        """Largest scaled deficit per time, shape (N,)."""
        return np.max([d / SCALES[k.split(":")[0]] for k, d in self.deficits.items()], axis=0)

    def binding(self):
        """``(requirement, time index, deficit)`` of the largest scaled deficit (the binding
        requirement; the least slack one when every requirement is met)."""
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


def _masked(defined, x):
    """``x`` where the margins are defined (NaN counted as missed), ``inf`` elsewhere."""
    return np.where(defined, np.nan_to_num(x, nan=np.inf, neginf=-1e300), np.inf)


def margin_deficits(goals, stable, gm_upper_db, gm_lower_db, pm_deg, disk, delay) -> dict:
    """Deficits of the margin goals (:class:`~gnc_slosh.description.requirements.MarginGoals`)
    for margins of any common shape: ``stability`` (-1 stable, ``inf`` not) and one array per
    goal (units of :data:`UNITS`; ``inf`` where the closed loop is unstable or a margin is
    undefined)."""
    st = np.asarray(stable, bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        defined = st & (np.asarray(disk, float) > 0)

        def d(x):
            return _masked(defined, x)

        out = {"stability": np.where(defined, -1.0, np.inf),
               "gain_margin_upper": d(goals.gain_margin_upper_db - np.asarray(gm_upper_db)),
               "gain_margin_lower": d(np.asarray(gm_lower_db) + goals.gain_margin_lower_db),
               "phase_margin": d(goals.phase_margin_deg - np.asarray(pm_deg))}
        if goals.disk_margin > 0:
            out["disk_margin"] = d(goals.disk_margin - np.asarray(disk))
        if goals.delay_margin > 0:
            out["delay_margin"] = d(goals.delay_margin - np.asarray(delay))
    return out


def verify(vehicle, ctrl, req, times=None) -> Verification:
    """Check the requirements ``req`` (:class:`~gnc_slosh.description.requirements.
    TuneRequirements`) for the controller ``ctrl`` at every trajectory time (or ``times``)."""
    stack = controller_margins(vehicle, ctrl, times)
    out = margin_deficits(req.margins, stack.closed_loop_stable, stack.gain_margin_upper_db,
                          stack.gain_margin_lower_db, stack.phase_margin_deg,
                          stack.disk_margin, stack.delay_margin)
    defined = np.isfinite(out["stability"])

    def d(x):
        return _masked(defined, x)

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


@dataclass(frozen=True, eq=False)
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    controller : Controller
        The best scheduled controller found (fewest failing times, then smallest deficit).
    verification : Verification
        Its verification at every trajectory time.
    design_times : ndarray
        Its design (breakpoint) times, s.
    gammas : ndarray
        Closed-loop H-infinity norm of each design point.
    constraint_violation : ndarray
        Largest normalised loop-constraint violation on the design grid of each design point
        (<= 0: the hard constraints hold there).
    history : list of dict
        One entry per verification: design times, failing times, binding requirement (and
        for a dispersed verification, ``dispersed_failing`` and ``dispersed_samples``
        instead of the binding requirement).
    ok : bool
        Verification holds at every time (and, with a dispersion file, its verdict holds).
    stop_reason : str
    elapsed_s : float
        Wall-clock time of the whole run, s.
    design_s : float
        Wall-clock time from the start to the end of the last design, s (what the time limit
        bounds).
    verification_s : float
        Wall-clock time of the last nominal verification, s (it may follow the time limit).
    dispersed : DispersedVerification or None
        The margin goals over the dispersed samples (with a ``[dispersions]`` table and a
        nominal design verified at every time).
    dispersed_design : tuple of (int, float, float)
        ``(sample, time, design time)`` of each dispersed vehicle that joined the design set.
    """

    controller: Controller
    verification: Verification
    design_times: np.ndarray
    gammas: np.ndarray
    constraint_violation: np.ndarray
    history: list
    ok: bool
    stop_reason: str
    elapsed_s: float
    design_s: float = 0.0
    verification_s: float = 0.0
    dispersed: DispersedVerification | None = None
    dispersed_design: tuple = ()


def _snap(vehicle, t):
    traj = np.asarray(vehicle.trajectory.t, float)
    return float(traj[np.argmin(np.abs(traj - t))])


class _Designer:
    """Designs at single times, warm-started from the nearest earlier design."""

    def __init__(self, vehicle, req):
        self.vehicle, self.req = vehicle, req
        m, opt = req.margins, req.design
        self.sections = req.structure.sections
        self.block = attitude_block(self.sections)
        self.region = NicholsRegion(m.gain_margin_upper_db + opt.design_margin_db,
                                    m.gain_margin_lower_db + opt.design_margin_db,
                                    min(m.phase_margin_deg + opt.design_margin_deg, 179.0))
        self.bands = [(b.omega_min, b.omega_max, b.max_gain_db - opt.design_margin_db)
                      for b in req.gain_bands]
        self.W_T = complementary_weight(opt.bandwidth, peak=2.0, high_freq=0.5)
        self.disk_alpha = min(max(m.disk_margin, 2.0 / 3.0), 1.9)
        self.deadline: float | None = None
        self.finished: float | None = None

    def models(self, times):
        st = pitch_plane_models(frozen_time_properties(self.vehicle, np.asarray(times, float)))
        return [st.at(i) for i in range(len(times))]

    def design(self, t, neighbours, theta0, extra=(), deadline=None):
        """(theta, gamma, violation) at ``t`` over it, the midpoints to ``neighbours`` and the
        ``extra`` models (dispersed vehicles); past ``deadline`` (a :func:`time.perf_counter`
        value) every optimiser stops at its next iteration and the best point so far is kept.
        ``self.finished`` is the :func:`time.perf_counter` value at which it returned."""
        self.deadline = deadline
        try:
            return self._design(t, neighbours, theta0, extra)
        finally:
            self.finished = time.perf_counter()

    def _design(self, t, neighbours, theta0, extra):
        req, opt = self.req, self.req.design
        models = self.models([t] + [0.5 * (t + s) for s in neighbours]) + list(extra)
        lc = LoopConstraints(models, self.block, actuator=req.actuator,
                             delay=req.hardware.delay, region=self.region,
                             gain_bands=tuple(self.bands), crossover=req.crossover, weight=10.0)
        kw = dict(actuator=req.actuator, delay=req.hardware.delay, disk_alpha=self.disk_alpha,
                  W_T=self.W_T, max_iter=opt.max_iter, sections=self.sections,
                  omega_max=req.structure.omega_max, zeta_max=req.structure.zeta_max)
        warm = [] if theta0 is None else (list(theta0) if isinstance(theta0, list)
                                          else [theta0])
        pd = [initial_pd(models[0], omega_n=f * opt.omega_n, sections=self.sections)
              for f in (1.0, 0.5, 2.0)]
        feasible = None
        if self.bands and self.sections:
            # a PD start destabilises the lightly damped mode of a gain-stabilised band: find a
            # stabilising start that meets the constraints first (phase 1), notched starts too
            feasible = self._phase1_warm(lc, models, warm, self._notched(models[0]) + pd)
        starts = ([feasible.theta] if feasible is not None and feasible.stable else []) + warm + pd
        r = self._hinf(models, starts, lc, kw)
        if r is None or lc.worst(r.theta) > 0:
            if feasible is None:   # the H-infinity design misses the constraints: phase 1
                feasible = self._phase1(lc, models, ([] if r is None else [r.theta]) + warm
                                        + self._notched(models[0]) + pd)
                if feasible.stable:
                    r2 = self._hinf(models, [feasible.theta], lc, kw)
                    if r2 is not None and (r is None or lc.worst(r2.theta) < lc.worst(r.theta)):
                        r = r2
            if feasible.stable and (r is None or lc.worst(r.theta) > 0):
                # the grid may have been refined since phase 1 ended: judge both on it now
                w = lc.worst(feasible.theta)
                if r is None or (w <= 0 and lc.refine(feasible.theta) == 0
                                 and lc.worst(feasible.theta) <= 0):
                    # no H-infinity design, or it left the feasible set: keep phase 1's
                    return (feasible.theta, self._gamma(models, feasible.theta, kw),
                            lc.worst(feasible.theta))
        if r is None:   # no start stabilises: keep the first one, verification reports it
            return starts[0], np.inf, lc.worst(starts[0])
        return r.theta, r.gamma, lc.worst(r.theta)

    def _notched(self, model):
        """Notched PD starts (none without gain-stabilised bands)."""
        opt = self.req.design
        bands = [(a, b) for a, b, _ in self.bands]
        if not bands or not self.sections:
            return []
        lowest = min(a for a, _ in bands)
        return [initial_notched(model, bands, omega_n=f * opt.omega_n,
                                omega_lowpass=g * lowest, sections=self.sections,
                                omega_max=self.req.structure.omega_max)
                for f in (0.5, 0.8, 1.2) for g in (0.5, 0.9)]

    def _phase1_warm(self, lc, models, warm, cold):
        """Phase 1 from each warm start on its own (the one with the smaller violation wins:
        a new point between two designs follows the neighbour it suits best), else from the
        cold starts."""
        found = [f for f in (self._phase1(lc, models, [th]) for th in warm) if f.stable]
        if found and self._late():
            return min(found, key=lambda f: lc.worst(f.theta))
        if found:
            return min(found, key=lambda f: lc.worst(f.theta))
        return self._phase1(lc, models, cold)

    def _phase1(self, lc, models, starts):
        req = self.req
        plants = [attitude_design_plant(m, actuator=req.actuator, delay=req.hardware.delay)
                  for m in models]
        bounds = section_bounds(self.sections, req.structure.omega_max, req.structure.zeta_max)
        return minimise_violation(lc, plants, starts, bounds=bounds, deadline=self.deadline)

    def _late(self):
        return self.deadline is not None and time.perf_counter() > self.deadline

    def _hinf(self, models, starts, lc, kw):
        """The penalised H-infinity design from the first start that works (None if none)."""
        opt = self.req.design
        with warnings.catch_warnings():
            # the design plant has no feedthrough to z and no measurement noise (singular by
            # construction, as in design_schedule); the section bounds keep it bounded
            warnings.filterwarnings("ignore", message="hinfstruct: singular problem")
            r = None
            for th in starts:
                try:
                    r = design_point(models, th, starts=opt.starts, penalty=lc,
                                     deadline=self.deadline, **kw)
                    break
                except SolverError:
                    continue
            if r is None:
                return None
            weight = lc.weight
            for _ in range(2):   # exact penalty: raise the factor while a constraint is violated
                if self._late() or (lc.worst(r.theta) <= 0 and lc.refine(r.theta) == 0):
                    break   # (also between the grid points)
                lc.weight *= 10.0
                try:
                    r = design_point(models, r.theta, starts=1, penalty=lc,
                                     deadline=self.deadline, **kw)
                except SolverError:   # keep the last design
                    break
            lc.weight = weight
        return r

    def _gamma(self, models, theta, kw):
        """Closed-loop H-infinity norm of the design objective at ``theta`` (worst model)."""
        plants = [attitude_design_plant(m, actuator=kw["actuator"], delay=kw["delay"],
                                        disk_alpha=kw["disk_alpha"], W_T=kw["W_T"])
                  for m in models]
        return closed_loop_norm(plants, self.block, theta)


def _verification_times(traj, step):
    """The trajectory times, and with ``step > 0`` a grid of that step between them, s."""
    if not step > 0:
        return traj
    n = int(math.floor((traj[-1] - traj[0]) / step + 1e-9))
    grid = traj[0] + step * np.arange(n + 1)
    return np.unique(np.round(np.concatenate([traj, grid]), 9))


def _refinement_times(traj, v, designs, batch):
    """New design times: in each run of consecutive failing trajectory times (between two
    design points), its worst time (scaled deficits capped at 10: among unstable times, or
    equally bad ones, the one farthest from the design points, which bisects the span); the
    ``batch`` worst runs, worst first."""
    bad = np.flatnonzero(~v.ok)
    if bad.size == 0:
        return []
    known = np.array(sorted(designs))
    dist = np.min(np.abs(traj[bad, None] - known[None]), axis=1)
    score = np.minimum(v.normalised()[bad], 10.0)
    # a run ends at a gap in the failing indices or at a design point
    cut = np.searchsorted(known, traj[bad], side="right")
    run = np.cumsum(np.r_[0, (np.diff(bad) > 1) | (np.diff(cut) != 0)])
    picks = []
    for r in np.unique(run):
        sel = np.flatnonzero(run == r)
        order = sel[np.lexsort((-dist[sel], -score[sel]))]
        for j in order:
            if float(traj[bad[j]]) not in designs:
                picks.append((-score[j], -dist[j], float(traj[bad[j]])))
                break
    return [t for *_, t in sorted(picks)[:batch]]


def _controller(req, designs):
    t = np.array(sorted(designs))
    th = np.array([designs[k][0] for k in t])
    if t.size == 1:   # a constant schedule still needs two breakpoints to cover the span
        t, th = np.array([t[0], t[0] + 1e-6]), np.vstack([th, th])
    return scheduled_controller(t, th, actuator=req.actuator, delay=req.hardware.delay,
                                name=f"gnc-slosh tune: {req.name}",
                                requirements=req.controller_requirements(),
                                source=f"gnc-slosh tune with {req.name} (phase-1 feasibility "
                                       f"and hinfstruct at {len(designs)} design points)")


def _neighbours(times, t):
    """The design times next to ``t`` in ``times`` (one each side, where there is one)."""
    ordered = sorted(times)
    i = ordered.index(t)
    return ordered[max(i - 1, 0):i] + ordered[i + 1:i + 2]


def _entry(designs, v: Verification, vt, t_start):
    """History entry of a nominal verification ``v`` at the times ``vt``."""
    name, k, amount = v.binding()
    return {"design_times": sorted(designs), "failing": int((~v.ok).sum()), "binding": name,
            "binding_time": float(vt[k]), "deficit": amount,
            "elapsed_s": time.perf_counter() - t_start}


def _score(v: Verification):
    return (int((~v.ok).sum()), float(np.max(v.normalised())))


def tune(vehicle, req, *, time_limit=None, progress=None) -> TuneResult:
    """Design, verify and refine a scheduled attitude controller for ``req``.

    Parameters
    ----------
    vehicle : Vehicle
    req : TuneRequirements
    time_limit : float, optional
        Wall-clock limit, s (default ``req.design.time_limit``) of the design: checked inside
        the optimisers (each BFGS / L-BFGS-B iteration, phase 1, each start), and before each
        design point; once it has passed, no design point starts and the running one stops at
        its next iteration with its best point so far.  The verification of what it has then
        follows (``TuneResult.verification_s`` says how long it took).
    progress : callable, optional
        ``progress(label)`` called before each design point (its time, the number of points
        and the elapsed time against the limit) and each verification.

    Returns
    -------
    TuneResult
    """
    t_start = time.perf_counter()
    limit = req.design.time_limit if time_limit is None else float(time_limit)
    deadline = t_start + limit
    say = progress or (lambda label: None)

    def late():
        return time.perf_counter() > deadline

    def clock():
        return f"{time.perf_counter() - t_start:.0f} of {limit:g} s"
    traj = np.asarray(vehicle.trajectory.t, float)
    t0, t1 = float(traj[0]), float(traj[-1])
    opt = req.design
    auto = opt.times is None
    if auto:
        pending = sorted({_snap(vehicle, t) for t in np.linspace(t0, t1, opt.initial_points)})
    else:
        pending = [float(t) for t in opt.times]
        if pending[0] > t0 + 1e-9 or pending[-1] < t1 - 1e-9:
            from ..errors import InputError
            raise InputError(req.source, "design.times", [pending[0], pending[-1]],
                             f"must cover the trajectory [{t0:g}, {t1:g}] s (gains are "
                             "never extrapolated)")
    spec = None if req.dispersions is None else _load_spec(req)
    vt = _verification_times(traj, opt.verify_step)
    designer = _Designer(vehicle, req)
    designs: dict[float, tuple] = {}
    history: list[dict] = []
    best, stall, reason = None, 0, ""
    redone: dict[float, int] = {}
    verification_s = 0.0
    while True:
        final = set(designs) | set(pending)
        cut = False
        for t in sorted(pending):   # (and the time limit inside each design, via ``deadline``)
            if late() and designs and min(designs) <= t0 + 1e-9 and max(designs) >= t1 - 1e-9:
                cut = True   # (the first points are designed, fast once late: they cover the span)
                break
            nb = _neighbours(final, t)
            # warm starts: the nearest other design, then the one on the other side of ``t``
            near = sorted((s for s in designs if s != t), key=lambda s: abs(s - t))
            other = [s for s in near[1:] if (s - t) * (near[0] - t) < 0][:1]
            warm = [designs[s][0] for s in near[:1] + other] or None
            last = "" if not history else (
                f"; {history[-1]['failing']} failing, {history[-1]['binding']} at "
                f"{history[-1]['binding_time']:g} s")
            if t in designs:   # a design point that fails itself: again, from its neighbours
                say(f"redesign at t = {t:g} s ({len(designs)} points, {clock()}{last})")
                redone[t] = redone.get(t, 0) + 1
                again = designer.design(t, nb, warm, deadline=deadline)
                if again[2] < designs[t][2]:
                    designs[t] = again
                continue
            say(f"design point {len(designs) + 1} at t = {t:g} s ({clock()}{last})")
            designs[t] = designer.design(t, nb, warm, deadline=deadline)
        pending = []
        ctrl = _controller(req, designs)
        say(f"verification at {vt.size} times ({clock()})")
        t_verify = time.perf_counter()
        v = verify(vehicle, ctrl, req, vt)
        verification_s = time.perf_counter() - t_verify
        score = _score(v)
        history.append(_entry(designs, v, vt, t_start))
        if best is None or score < best[0]:
            best, stall = (score, ctrl, v, dict(designs)), 0
        else:
            stall += 1
        if score[0] == 0:
            reason = "verified at every trajectory time" + (
                f" and every {opt.verify_step:g} s between" if opt.verify_step > 0 else "")
            break
        if not auto:
            reason = "fixed design times: verification fails"
            break
        if cut or t_verify > deadline:
            reason = f"time limit of {limit:g} s reached"
            break
        if len(designs) >= opt.max_points:
            reason = f"max_points = {opt.max_points} design points reached"
            break
        if stall >= _STALL:
            reason = f"no progress over {_STALL} refinements"
            break
        new = _refinement_times(vt, v, designs, _BATCH)
        redo = [float(vt[k]) for k in np.flatnonzero(~v.ok)
                if float(vt[k]) in designs and redone.get(float(vt[k]), 0) < _REDO]
        if not new and not redo:
            reason = (f"every failing time is a design point, designed {_REDO + 1} times")
            break
        pending = new[:max(0, opt.max_points - len(designs))] + redo[:_BATCH]
        if not pending:
            reason = f"max_points = {opt.max_points} design points reached"
            break
    score, ctrl, v, designs = best
    dispersed, joined = None, []
    if spec is not None and score[0] == 0 and late():
        reason += "; dispersed verification not run: time limit reached"
    elif spec is not None and score[0] == 0:
        ctrl, v, designs, dispersed, joined, note = _dispersed_rounds(
            vehicle, req, spec, vt, designer, designs, ctrl, v, say,
            deadline=deadline, history=history, t_start=t_start)
        reason += note
    t = np.array(sorted(designs))
    ok = bool(score[0] == 0 and (spec is None or (dispersed is not None and dispersed.met)))
    return TuneResult(controller=ctrl, verification=v, design_times=t,
                      gammas=np.array([designs[s][1] for s in t]),
                      constraint_violation=np.array([designs[s][2] for s in t]),
                      history=history, ok=ok, stop_reason=reason,
                      elapsed_s=time.perf_counter() - t_start,
                      design_s=(designer.finished or t_start) - t_start,
                      verification_s=verification_s, dispersed=dispersed,
                      dispersed_design=tuple(joined))


def _load_spec(req):
    """The requirements' dispersion file, read before any design (errors name the
    requirements file and ``dispersions.file``)."""
    from ..dispersions import load_dispersions

    try:
        return load_dispersions(req.dispersions.path)
    except InputError as exc:
        raise InputError(req.source, "dispersions.file", str(req.dispersions.path),
                         f"the dispersion file is not valid: {exc}") from None


def _dispersed_rounds(vehicle, req, spec, vt, designer, designs, ctrl, v, say, *, deadline,
                      history, t_start):
    """Verify over the dispersion file's samples; while the verdict fails, the worst failing
    samples (at their worst times) join the design point nearest that time, which is designed
    again; a redesign is kept only when the nominal verification still holds at every time.
    Returns the best consistent (controller, verification, designs, dispersed verification,
    joined samples) seen: the verdict first, then the fewest failing samples."""
    from ..dispersions import make_context, sample_values
    from ._tune_dispersed import sample_model, verify_dispersed

    opt = req.dispersions
    values = sample_values(spec)
    traj = np.asarray(vehicle.trajectory.t, float)
    extra: dict[float, list] = {}
    joined: list[tuple[int, float, float]] = []
    best, note = None, ""
    for rnd in range(opt.rounds + 1):
        say(f"dispersed verification ({spec.samples} samples x {traj.size} times)")
        dv = verify_dispersed(vehicle, ctrl, req, spec)
        history.append({"design_times": sorted(designs), "failing": 0,
                        "dispersed_failing": dv.k, "dispersed_samples": dv.n,
                        "elapsed_s": time.perf_counter() - t_start})
        if best is None or (dv.met, -dv.k) > (best[3].met, -best[3].k):
            best = (ctrl, v, dict(designs), dv, list(joined))
        if dv.met:
            break
        worst = dv.worst(opt.design_samples)
        if rnd == opt.rounds or not worst:
            break
        if time.perf_counter() > deadline:
            note = " (time limit reached)"
            break
        trial_extra = {td: list(ms) for td, ms in extra.items()}
        added = []
        ctx = make_context(vehicle, ctrl, spec)   # the nominal properties, once per round
        for smp, k in worst:
            td = min(designs, key=lambda d: abs(d - traj[k]))
            trial_extra.setdefault(td, []).append(sample_model(ctx, values[smp], k))
            added.append((smp, float(traj[k]), td))
        trial = dict(designs)
        for td in sorted({a[2] for a in added}):
            nb = _neighbours(trial, td)
            say(f"design at t = {td:g} s with {len(trial_extra[td])} dispersed vehicle(s)")
            trial[td] = designer.design(td, nb, designs[td][0], extra=trial_extra[td],
                                        deadline=deadline)
        ctrl2 = _controller(req, trial)
        v2 = verify(vehicle, ctrl2, req, vt)
        if np.any(~v2.ok):
            name, k, amount = v2.binding()
            history.append(_entry(trial, v2, vt, t_start))
            note = (f"; the design with dispersed vehicles {[a[0] for a in added]} fails the "
                    f"nominal verification ({deficit_text(name, amount)} at t = {vt[k]:g} "
                    "s): not kept")
            break
        designs, ctrl, v, extra = trial, ctrl2, v2, trial_extra
        joined += added
    assert best is not None   # the loop runs at least once
    ctrl, v, designs, dv, joined = best
    verdict = "holds" if dv.met else "does not hold"
    return ctrl, v, designs, dv, joined, (
        f"; dispersed: {dv.k} of {dv.n} samples fail, the {spec.probability:g} / "
        f"{spec.confidence:g} verdict {verdict}{note}")


def deficit_text(name, amount) -> str:
    """``'phase_margin short by 3.2 deg'`` (or ``'closed loop unstable'``)."""
    base = name.split(":")[0]
    if not math.isfinite(amount) or base == "stability":
        return "closed loop unstable" if base == "stability" or amount > 0 else name
    unit = UNITS[base]
    word = "short by" if amount > 0 else "met with slack"
    return f"{name} {word} {abs(amount):.3g}{' ' + unit if unit else ''}"
