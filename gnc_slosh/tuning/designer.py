r"""The point designer of ``gnc-slosh tune``: one design time, its neighbours, hard constraints.

At each design time, the structured H-infinity problem of :mod:`gnc_slosh.synthesis.schedule`
(disk-margin and complementary-sensitivity objective,
:func:`~gnc_slosh.synthesis.schedule.design_point`) over the point and the points halfway to its neighbouring design times (the
rule of :func:`~gnc_slosh.synthesis.schedule.design_model_times`, shared with
:func:`~gnc_slosh.synthesis.design_schedule`), with the requirements as hard
constraints (:class:`gnc_slosh.synthesis.loopshape.LoopConstraints`: the Nichols exclusion
region, the gain-stabilised bands and the crossover range, tightened by the design margins);
the penalty factor grows tenfold (at most twice) while a constraint is still violated on the
grid or between its points (:meth:`~gnc_slosh.synthesis.loopshape.LoopConstraints.refine`).
With gain-stabilised bands, or when that design misses the constraints, a phase-1 search
(:func:`gnc_slosh.synthesis.feasibility.minimise_violation`, from the nearest design and from
notched PD starts, :func:`gnc_slosh.synthesis.schedule.initial_notched`) finds a stabilising
controller that meets them first; it starts the design, and is kept when the design leaves
the feasible set.  A deadline (``time.perf_counter()`` value) reaches every optimiser.
With ``bending_frequency_scales`` the models of the scaled-bending vehicles
(:func:`gnc_slosh.tuning.robust.scaled_vehicle`) at the same times join the loop constraints
and phase 1's stability test (robust design models; the H-infinity objective stays nominal),
and a ``delay_margin`` goal widens the lag side of the Nichols region
(:class:`~gnc_slosh.synthesis.loopshape.NicholsRegion`).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import SolverError
from ..models.stack import pitch_plane_models
from ..properties import frozen_time_properties
from ..synthesis.feasibility import closed_loop_norm, minimise_violation
from ..synthesis.loopshape import LoopConstraints, NicholsRegion
from ..synthesis.schedule import (attitude_block, attitude_design_plant, default_t_weight,
                                  design_model_times, design_point, initial_notched, initial_pd,
                                  scheduled_controller, section_bounds)
from .robust import corner_vehicles, scaled_vehicles

if TYPE_CHECKING:
    from ..description.controller import Controller
    from ..description.requirements import TuneRequirements
    from ..description.vehicle import Vehicle
    from .verification import Verification

__all__ = ["PointDesigner", "refinement_times", "schedule_controller", "snap"]

#: The designed delay margin is the required one times this (the design grid samples the
#: exact loop; the verification decides).
_DELAY_TIGHTENING = 1.05


def snap(vehicle: Vehicle, t: float) -> float:
    """The trajectory time nearest ``t``.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (its trajectory).
    t : float
        Time, s.

    Returns
    -------
    float
    """
    traj = np.asarray(vehicle.trajectory.t, float)
    return float(traj[np.argmin(np.abs(traj - t))])



class PointDesigner:
    """Designs at single times, warm-started from the nearest earlier design.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    req : TuneRequirements
        The requirements (the Nichols region and bands tightened by the design margins).
    """

    def __init__(self, vehicle: Vehicle, req: TuneRequirements) -> None:
        self.vehicle, self.req = vehicle, req
        m, opt = req.margins, req.design
        self.sections = req.structure.sections
        self.block = attitude_block(self.sections)
        self.region = NicholsRegion(m.gain_margin_upper_db + opt.design_margin_db,
                                    m.gain_margin_lower_db + opt.design_margin_db,
                                    min(m.phase_margin_deg + opt.design_margin_deg, 179.0),
                                    delay_margin=_DELAY_TIGHTENING * m.delay_margin)
        #: The vehicles with scaled bending frequencies (robust design models).
        self.scaled = [v for _, v in scaled_vehicles(vehicle, req)]
        #: The corners of ``[design] corners`` (robust design models, margins only).
        self.corners = [v for _, v in corner_vehicles(vehicle, req)]
        self.bands = [(b.omega_min, b.omega_max, b.max_gain_db - opt.design_margin_db)
                      for b in req.gain_bands]
        self.W_T = default_t_weight(opt.bandwidth)
        self.disk_alpha = min(max(m.disk_margin, 2.0 / 3.0), 1.9)
        self.deadline: float | None = None
        self.finished: float | None = None
        self._robust: list = []

    def models(self, times: Sequence[float], vehicle: Vehicle | None = None) -> list:
        """Pitch-plane models at ``times``.

        Parameters
        ----------
        times : array_like
            Times, s.
        vehicle : Vehicle, optional
            Another vehicle (a scaled one; default the designer's).

        Returns
        -------
        list of control.StateSpace
        """
        v = self.vehicle if vehicle is None else vehicle
        st = pitch_plane_models(frozen_time_properties(v, np.asarray(times, float)))
        return [st.at(i) for i in range(len(times))]

    def design(self, t: float, neighbours: list[float], theta0: np.ndarray | list | None,
               extra: Sequence = (), deadline: float | None = None) -> tuple:
        """One design point.

        Parameters
        ----------
        t : float
            Design time, s.
        neighbours : list of float
            Neighbouring design times (their midpoints are designed for too), s.
        theta0 : ndarray or list of ndarray or None
            Warm starts.
        extra : sequence of control.StateSpace
            More models (dispersed vehicles).
        deadline : float, optional
            A ``time.perf_counter()`` value: past it every optimiser stops at its next
            iteration and the best point so far is kept.

        Returns
        -------
        tuple
            ``(theta, gamma, violation)``; ``self.finished`` is the
            ``time.perf_counter()`` value at which it returned.
        """
        self.deadline = deadline
        try:
            return self._design(t, neighbours, theta0, extra)
        finally:
            self.finished = time.perf_counter()

    def evaluate(self, t: float, neighbours: list[float], theta: np.ndarray) -> tuple:
        """A given parameter vector as the design point at ``t``, not optimised (the design
        of a neighbour copied into its family's gap).

        Parameters
        ----------
        t : float
            Design time, s.
        neighbours : list of float
            Neighbouring design times, s (as for :meth:`design`).
        theta : ndarray
            The parameters.

        Returns
        -------
        tuple
            ``(theta, gamma, violation)`` of the design objective and the hard constraints
            of :meth:`design` at ``t`` (the violation on the design grid, refined between its
            points where it holds there).
        """
        models, lc, kw = self._problem(t, neighbours, ())
        theta = np.array(theta, float)
        worst = lc.worst(theta)
        if worst <= 0 and lc.refine(theta):   # (and between the grid points)
            worst = lc.worst(theta)
        return theta, self._gamma(models, theta, kw), worst

    def _problem(self, t, neighbours, extra):
        """Design models, hard constraints and synthesis options of the point at ``t``."""
        req, opt = self.req, self.req.design
        times = design_model_times(t, neighbours)
        nominal = self.models(times)
        models = nominal + list(extra)   # the H-infinity objective's models
        # robust design models: the scaled-bending vehicles at the same times join the hard
        # constraints and the stability of phase 1 (not the H-infinity objective)
        # (the bands and the crossover range on the nominal models, and on the scaled ones
        # with robust_bands; the Nichols region on all: the corners and the dispersed
        # samples, which the verification checks on the margins only, included)
        scaled = [m for v in self.scaled for m in self.models(times, v)]
        corners = [m for v in self.corners for m in self.models(times, v)]
        banded = nominal + scaled if opt.robust_bands else list(nominal)
        free = list(extra) + (corners if opt.robust_bands else scaled + corners)
        lc = LoopConstraints(banded + free, self.block, servo=req.hardware,
                             region=self.region, gain_bands=tuple(self.bands),
                             crossover=req.crossover, weight=10.0, band_models=len(banded))
        self._robust = scaled + corners
        kw = dict(servo=req.hardware, disk_alpha=self.disk_alpha,
                  W_T=self.W_T, max_iter=opt.max_iter, sections=self.sections,
                  omega_max=req.structure.omega_max, zeta_max=req.structure.zeta_max,
                  zeta_min=req.structure.zeta_min)
        return models, lc, kw

    def _design(self, t, neighbours, theta0, extra):
        opt = self.req.design
        models, lc, kw = self._problem(t, neighbours, extra)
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
                                omega_max=self.req.structure.omega_max,
                                zeta_notch=max(1e-3, self.req.structure.zeta_min))
                for f in (0.5, 0.8, 1.2) for g in (0.5, 0.9)]

    def _phase1_warm(self, lc, models, warm, cold):
        """Phase 1 from each warm start on its own (the one with the smaller violation wins:
        a new point between two designs follows the neighbour it suits best), and from the
        cold starts too when no warm start is stable or the best one still violates a
        constraint (a stable but infeasible warm start does not shut them out)."""
        found = [f for f in (self._phase1(lc, models, [th]) for th in warm) if f.stable]
        if found:
            best = min(found, key=lambda f: lc.worst(f.theta))
            if lc.worst(best.theta) <= 0 or self._late():
                return best
            cold_f = self._phase1(lc, models, cold)
            if cold_f.stable and lc.worst(cold_f.theta) < lc.worst(best.theta):
                return cold_f
            return best
        return self._phase1(lc, models, cold)

    def _phase1(self, lc, models, starts):
        req = self.req
        plants = [attitude_design_plant(m, servo=req.hardware)
                  for m in list(models) + self._robust]
        bounds = section_bounds(self.sections, req.structure.omega_max, req.structure.zeta_max,
                                req.structure.zeta_min)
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
        plants = [attitude_design_plant(m, servo=kw["servo"], disk_alpha=kw["disk_alpha"],
                                        W_T=kw["W_T"])
                  for m in models]
        return closed_loop_norm(plants, self.block, theta)



def refinement_times(traj: np.ndarray, v: Verification, designs: Mapping[float, Any],
                     batch: int) -> list[float]:
    """New design times from a failing verification.

    Parameters
    ----------
    traj : ndarray
        Verification times, s.
    v : Verification
        Its verification.
    designs : mapping of float
        Current design times, s.
    batch : int
        At most this many new times.

    Returns
    -------
    list of float
        In each run of consecutive failing times (between two design points), its worst
        time (scaled deficits capped at 10: among unstable times, or equally bad ones, the
        one farthest from the design points, which bisects the span); the ``batch`` worst
        runs, worst first.
    """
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



def schedule_controller(req: TuneRequirements, designs: Mapping[float, tuple]) -> Controller:
    """The scheduled controller of the design points.

    Parameters
    ----------
    req : TuneRequirements
        Servo, delay, name and requirements written into it.
    designs : mapping of float to tuple
        ``{time: (theta, gamma, violation)}``.

    Returns
    -------
    Controller
    """
    t = np.array(sorted(designs))
    th = np.array([designs[k][0] for k in t])
    if t.size == 1:   # a constant schedule still needs two breakpoints to cover the span
        t, th = np.array([t[0], t[0] + 1e-6]), np.vstack([th, th])
    ctrl = scheduled_controller(t, th, servo=req.hardware,
                                name=f"gnc-slosh tune: {req.name}",
                                requirements=req.controller_requirements(),
                                source=f"gnc-slosh tune with {req.name} (phase-1 feasibility "
                                       f"and hinfstruct at {len(designs)} design points)")
    # the loop-shape limits travel with it (gnc-slosh margins checks them)
    return dataclasses.replace(ctrl, gain_bands=tuple(req.gain_bands), crossover=req.crossover)

