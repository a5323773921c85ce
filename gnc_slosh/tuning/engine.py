r"""The design iteration of ``gnc-slosh tune``: design at design points, verify along the whole
trajectory, add the worst time of each run of failing times, repeat.

Design: :class:`gnc_slosh.tuning.designer.PointDesigner`, each point warm-started from its
neighbours' designs.  Verification: :func:`gnc_slosh.tuning.verify`, on the grid of the
trajectory times and ``verify_step`` first, then, where that holds, continuously between the
samples (the verdict); with ``[design] start`` a new design point keeps that controller's
parameters at its time where they meet the point's hard constraints, and is otherwise
warm-started from them first (:mod:`gnc_slosh.tuning.start`); where the continuous
verification fails between two design points
that each hold (two design families), one is redesigned from the other's parameters
(:func:`_join_families`).  With ``bending_frequency_scales`` (and ``corners``) the
scaled-bending (and corner) vehicles are verified on the grid once the nominal verification
holds
(:mod:`gnc_slosh.tuning.robust`);
where they fail, their worst failing times join the design set as the nominal ones would.
With a ``[dispersions]`` table the dispersed samples are verified too
(``gnc_slosh.tuning.dispersed``).  The time limit is checked before each
design point and inside every optimiser (the deadline of the designer); the verification of
what the design has then follows.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..description.controller import Controller
from ..errors import InputError
from ..synthesis.schedule import schedule_neighbours
from .deficits import deficit_text
from .designer import PointDesigner, refinement_times, schedule_controller, snap
from .dispersed import DispersedVerification, sample_model, verify_dispersed
from .robust import BendingWorstCase, verify_bending
from .start import start_schedule
from .verification import Verification, verification_times, verify

if TYPE_CHECKING:
    from ..description.requirements import TuneRequirements
    from ..description.vehicle import Vehicle

__all__ = ["TuneResult", "DesignPoint", "HistoryEntry", "StopReason", "tune", "bending_text"]

#: Auto refinement stops after this many verifications without progress.
_STALL = 3
#: Auto refinement adds at most this many design points per verification (one per run of
#: consecutive failing times).
_BATCH = 4
#: A design point that itself fails the verification is designed again (from its neighbours)
#: at most this many times.
_REDO = 2


class StopReason(enum.Enum):
    """Why the design iteration stopped.

    Parameters
    ----------
    value : str
        A member's value (``StopReason("time limit") is StopReason.TIME_LIMIT``).
    names, module, qualname, type, start, boundary : optional
        The functional API of ``enum.Enum`` (not used here).
    """

    #: The verification holds at every time.
    VERIFIED = "verified"
    #: Fixed design times, and their verification fails.
    FIXED_TIMES = "fixed design times"
    #: The time limit was reached.
    TIME_LIMIT = "time limit"
    #: ``max_points`` design points were reached.
    MAX_POINTS = "max points"
    #: No progress over several refinements.
    STALLED = "stalled"
    #: Every failing time is a design point, designed the maximum number of times.
    REDESIGNED = "redesigned"


@dataclass(frozen=True, eq=False)
class DesignPoint:
    """One design point of the schedule.

    Attributes
    ----------
    time : float
        Design (breakpoint) time, s.
    theta : ndarray
        Parameters of the attitude block
        (:func:`~gnc_slosh.synthesis.schedule.attitude_block`).
    gamma : float
        Closed-loop H-infinity norm of the design objective (worst model).
    violation : float
        Largest normalised loop-constraint violation on its design grid (<= 0: the hard
        constraints hold there).
    """

    time: float
    theta: np.ndarray
    gamma: float
    violation: float


@dataclass(frozen=True)
class HistoryEntry:
    """One verification of the iteration.

    Attributes
    ----------
    design_times : tuple of float
        The design times verified, s.
    failing : int
        Failing nominal verification times.
    binding : str or None
        Binding requirement (None for a dispersed verification).
    binding_time : float or None
        Its time, s.
    deficit : float or None
        Its deficit (units of ``gnc_slosh.tuning.UNITS``).
    elapsed_s : float
        Wall-clock time since the start of the run, s.
    dispersed_failing, dispersed_samples : int or None
        For a dispersed verification: failing and physical samples.
    """

    design_times: tuple
    failing: int
    binding: str | None
    binding_time: float | None
    deficit: float | None
    elapsed_s: float
    dispersed_failing: int | None = None
    dispersed_samples: int | None = None

    @property
    def is_dispersed(self) -> bool:
        """A verification over the dispersed samples."""
        return self.dispersed_samples is not None


@dataclass(frozen=True, eq=False)
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    controller : Controller
        The best scheduled controller found (verified; else passing the grid; then fewest
        failing samples, then smallest deficit).
    verification : Verification
        Its verification at every trajectory time.
    points : tuple of DesignPoint
        Its design points, by time.
    history : tuple of HistoryEntry
        One entry per verification (nominal or dispersed).
    ok : bool
        Verification holds at every time (and, with a dispersion file, its verdict holds).
    stop : StopReason
        Why the iteration stopped.
    stop_reason : str
        The same in words, with the notes of the dispersed rounds.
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
    bending : BendingWorstCase or None
        The scaled-bending and corner vehicles' grid verification of the controller and the
        worst case over the bending frequency (with ``bending_frequency_scales`` or
        ``corners``; None without, or when
        the nominal verification of the returned controller fails).
    """

    controller: Controller
    verification: Verification
    points: tuple
    history: tuple
    ok: bool
    stop: StopReason
    stop_reason: str
    elapsed_s: float
    design_s: float = 0.0
    verification_s: float = 0.0
    dispersed: DispersedVerification | None = None
    dispersed_design: tuple = ()
    bending: BendingWorstCase | None = None

    @property
    def design_times(self) -> np.ndarray:
        """Design (breakpoint) times, s."""
        return np.array([p.time for p in self.points])

    @property
    def gammas(self) -> np.ndarray:
        """Closed-loop H-infinity norm of each design point."""
        return np.array([p.gamma for p in self.points])

    @property
    def constraint_violation(self) -> np.ndarray:
        """Largest normalised loop-constraint violation of each design point."""
        return np.array([p.violation for p in self.points])


def _entry(designs, v: Verification, t_start) -> HistoryEntry:
    """History entry of a nominal verification ``v`` (at its own sample times)."""
    vt = v.times
    name, k, amount = v.binding()
    return HistoryEntry(design_times=tuple(sorted(designs)), failing=int((~v.ok).sum()),
                        binding=name, binding_time=float(vt[k]), deficit=amount,
                        elapsed_s=time.perf_counter() - t_start)


def _score(v: Verification):
    """Order of designs: verified (0), then passing the grid but failing between its times
    (1), then failing on the grid (2); then the failing samples and the worst deficit (the
    loop gives 0.5 to a nominal design verified between samples whose bending-frequency scales
    fail)."""
    bad = int((~v.ok).sum())
    stage = 0 if bad == 0 else (1 if v.continuous is not None else 2)
    return (stage, bad, float(np.max(v.normalised())))


def tune(vehicle: Vehicle, req: TuneRequirements, *, time_limit: float | None = None,
         progress: Callable[[str], None] | None = None) -> TuneResult:
    r"""Requirements in, verified scheduled controller out: design, verify and refine.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle and its trajectory (:func:`gnc_slosh.description.load_vehicle`).
    req : TuneRequirements
        The requirements (:func:`gnc_slosh.description.requirements.load_requirements`).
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

    Notes
    -----
    Each design point is the structured H-infinity design of
    :class:`~gnc_slosh.tuning.designer.PointDesigner` (Apkarian & Noll 2006, with the Nichols
    region, gain bands and crossover range as hard constraints, EUCASS 2023 Fig. 7); the
    schedule interpolates the parameters linearly in time and is verified by the margins
    engine at every trajectory time, then continuously between them
    (:func:`~gnc_slosh.tuning.verify`, :mod:`gnc_slosh.analysis.continuous`); two
    neighbouring design points between which it fails are joined into one design family
    (one redesigned from the other).  With
    ``times = "auto"`` the worst time of each run of failing times
    (:func:`~gnc_slosh.tuning.designer.refinement_times`) joins the design set until the
    verification holds, ``max_points`` is reached, the time limit passes or no progress is
    made (:class:`StopReason`).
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
    if opt.times is None:
        pending = sorted({snap(vehicle, t) for t in np.linspace(t0, t1, opt.initial_points)})
    else:
        pending = [float(t) for t in opt.times]
        if pending[0] > t0 + 1e-9 or pending[-1] < t1 - 1e-9:
            raise InputError(req.source, "design.times", [pending[0], pending[-1]],
                             f"must cover the trajectory [{t0:g}, {t1:g}] s (gains are "
                             "never extrapolated)")
    spec = None if req.dispersions is None else _load_spec(req)
    start = start_schedule(req, vehicle)   # ([design] start: every point's first warm start)
    vt = verification_times(traj, opt.verify_step)
    designer = PointDesigner(vehicle, req)
    designs: dict[float, tuple] = {}
    best, stall, reason, stop = None, 0, "", StopReason.VERIFIED
    history: list[HistoryEntry] = []
    redone: dict[float, int] = {}
    verification_s = 0.0
    while True:
        final = set(designs) | set(pending)
        cut = False
        for t in sorted(pending):   # (and the time limit inside each design, via ``deadline``)
            if late() and designs and min(designs) <= t0 + 1e-9 and max(designs) >= t1 - 1e-9:
                cut = True   # (the first points are designed, fast once late: they cover the span)
                break
            nb = schedule_neighbours(final, t)
            # warm starts: the nearest other design, then the one on the other side of ``t``
            near = sorted((s for s in designs if s != t), key=lambda s: abs(s - t))
            other = [s for s in near[1:] if (s - t) * (near[0] - t) < 0][:1]
            warm = ([start.theta(t)] if start is not None else []) \
                + [designs[s][0] for s in near[:1] + other] or None
            last = "" if not history else (
                f"; {history[-1].failing} failing, {history[-1].binding} at "
                f"{history[-1].binding_time:g} s")
            if t in designs:   # a design point that fails itself: again, from its neighbours
                say(f"redesign at t = {t:g} s ({len(designs)} points, {clock()}{last})")
                redone[t] = redone.get(t, 0) + 1
                again = designer.design(t, nb, warm, deadline=deadline)
                if again[2] < designs[t][2]:
                    designs[t] = again
                continue
            if start is not None:   # (a retune: where the start already holds, keep it)
                kept = designer.evaluate(t, nb, start.theta(t))
                if kept[2] <= 0:
                    say(f"design point {len(designs) + 1} at t = {t:g} s: the start holds "
                        f"({clock()}{last})")
                    designs[t] = kept
                    continue
            say(f"design point {len(designs) + 1} at t = {t:g} s ({clock()}{last})")
            designs[t] = designer.design(t, nb, warm, deadline=deadline)
        pending = []
        ctrl = schedule_controller(req, designs)
        say(f"verification at {vt.size} times ({clock()})")
        t_verify = time.perf_counter()
        # the grid first (cheap); where it holds, the continuous verification decides
        v = verify(vehicle, ctrl, req, vt, continuous=False)
        if v.ok.all():
            say(f"continuous verification from {vt.size} times ({clock()})")
            v = verify(vehicle, ctrl, req, vt)
        if not v.ok.all() and not late():
            # a failing span strictly between two design points, on the grid or between its
            # times: two design families (refinement would add points of either family)
            designs, v = _join_families(vehicle, req, designer, designs, v, vt, say,
                                        deadline=deadline)
            ctrl = schedule_controller(req, designs)
        check, bending = v, None   # (check: what the refinement follows)
        if v.ok.all() and (designer.scaled or designer.corners):
            say(f"verification of the "
                f"{_bending_vehicles(req.design.bending_frequency_scales, len(designer.corners))}"
                f" at {vt.size} times ({clock()})")
            bending = verify_bending(vehicle, ctrl, req, vt)
            if bending is not None and not bending.ok:
                check = bending.combined()
        verification_s = time.perf_counter() - t_verify
        # (nominal verified, a scaled vehicle failing: between verified and failing)
        score = _score(v) if check is v else (0.5,) + _score(check)[1:]
        history.append(_entry(designs, check, t_start))
        if best is None or score < best[0]:
            best, stall = (score, ctrl, v, dict(designs), bending), 0
        else:
            stall += 1
        if score[0] == 0:
            stop = StopReason.VERIFIED
            reason = v.verdict()
            break
        if not auto:
            stop, reason = StopReason.FIXED_TIMES, "fixed design times: verification fails"
            break
        if cut or t_verify > deadline:
            stop, reason = StopReason.TIME_LIMIT, f"time limit of {limit:g} s reached"
            break
        if len(designs) >= opt.max_points:
            stop = StopReason.MAX_POINTS
            reason = f"max_points = {opt.max_points} design points reached"
            break
        if stall >= _STALL:
            stop, reason = StopReason.STALLED, f"no progress over {_STALL} refinements"
            break
        new = refinement_times(check.times, check, designs, _BATCH)
        redo = [float(check.times[k]) for k in np.flatnonzero(~check.ok)
                if float(check.times[k]) in designs
                and redone.get(float(check.times[k]), 0) < _REDO]
        if not new and not redo:
            stop = StopReason.REDESIGNED
            reason = f"every failing time is a design point, designed {_REDO + 1} times"
            break
        pending = new[:max(0, opt.max_points - len(designs))] + redo[:_BATCH]
        if not pending:
            stop = StopReason.MAX_POINTS
            reason = f"max_points = {opt.max_points} design points reached"
            break
    score, ctrl, v, designs, bending = best
    dispersed, joined = None, []
    if spec is not None and score[0] == 0 and late():
        reason += "; dispersed verification not run: time limit reached"
    elif spec is not None and score[0] == 0:
        ctrl, v, designs, dispersed, joined, note = _dispersed_rounds(
            vehicle, req, spec, vt, designer, designs, ctrl, v, say,
            deadline=deadline, history=history, t_start=t_start)
        reason += note
        if joined and (designer.scaled or designer.corners):   # (the controller changed)
            bending = verify_bending(vehicle, ctrl, req, vt)
    if bending is not None:
        reason += "; " + bending_text(bending)
    points = tuple(DesignPoint(time=float(s), theta=designs[s][0], gamma=float(designs[s][1]),
                               violation=float(designs[s][2])) for s in sorted(designs))
    ok = bool(score[0] == 0 and (spec is None or (dispersed is not None and dispersed.met))
              and (bending is None or bending.ok))
    return TuneResult(controller=ctrl, verification=v, points=points, history=tuple(history),
                      ok=ok, stop=stop, stop_reason=reason, bending=bending,
                      elapsed_s=time.perf_counter() - t_start,
                      design_s=(designer.finished or t_start) - t_start,
                      verification_s=verification_s, dispersed=dispersed,
                      dispersed_design=tuple(joined))


def bending_text(bending: BendingWorstCase) -> str:
    """The worst case over the bending frequency in words.

    Parameters
    ----------
    bending : BendingWorstCase
        The scaled vehicles' verification.

    Returns
    -------
    str
    """
    name, where, t, amount = bending.binding()
    word = "hold" if bending.ok else "fail"
    what = _bending_vehicles(bending.scales[:len(bending.scales) - bending.corners],
                             bending.corners)
    return (f"{what} {word} on the grid (worst: {deficit_text(name, amount)} at {where}, "
            f"t = {t:g} s)")


def _bending_vehicles(scales, corners: int) -> str:
    """``"bending-frequency scales [0.85, 1.15] and 3 corner(s)"``."""
    return (f"bending-frequency scales {list(scales)}"
            + (f" and {corners} corner(s)" if corners else ""))


def _join_families(vehicle, req, designer, designs, v, vt, say, *, deadline):
    """Where the schedule fails between two design points that each hold (two design
    families: the interpolated controller between them does not stabilise or misses a
    requirement; found on the grid or between its times), move one into the other's
    family: the later point from the earlier, else the earlier from the later, each first as
    a copy of the other's parameters (:meth:`~gnc_slosh.tuning.designer.PointDesigner.
    evaluate`), then redesigned from them; a change is kept when the continuous verification
    of the schedule over the span of its neighbours holds.  Returns the
    designs and the continuous verification of the whole schedule (``v`` when nothing
    changed)."""
    known = np.array(sorted(designs))
    fixed_any = False
    for t_a, t_b in v.failing_spans()[:_BATCH]:
        i = int(np.searchsorted(known, t_a, side="right"))
        if i == 0 or i >= known.size or known[i] < t_b or known[i - 1] > t_a:
            continue      # a failing span at or around a design point: refinement's case
        a, b = float(known[i - 1]), float(known[i])
        joined = False
        for src, dst in ((a, b), (b, a)):
            for how in ("copy", "redesign"):
                if joined or time.perf_counter() > deadline:
                    break
                say(f"design families differ between t = {a:g} and {b:g} s: {how} at "
                    f"{dst:g} s from the design at {src:g} s")
                trial = dict(designs)
                nb = schedule_neighbours(trial, dst)
                # the copy stays in the other family by construction; the redesign, warm
                # started there, may return to its own (its optimum may lie in it)
                trial[dst] = (designer.evaluate(dst, nb, designs[src][0]) if how == "copy" else
                              designer.design(dst, nb, [designs[src][0]], deadline=deadline))
                span = list(nb) + [dst]
                # (design points added by the continuous verification lie off the grid: the
                # span's own points are samples too, so a span between grid times is checked)
                local = np.union1d(vt[(vt >= min(span) - 1e-9) & (vt <= max(span) + 1e-9)],
                                   span)
                if verify(vehicle, schedule_controller(req, trial), req, local).ok.all():
                    designs, fixed_any, joined = trial, True, True
    if not fixed_any:
        return designs, v
    return designs, verify(vehicle, schedule_controller(req, designs), req, vt)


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

    opt = req.dispersions
    values = sample_values(spec)
    traj = np.asarray(vehicle.trajectory.t, float)
    extra: dict[float, list] = {}
    joined: list[tuple[int, float, float]] = []
    best, note = None, ""
    for rnd in range(opt.rounds + 1):
        say(f"dispersed verification ({spec.samples} samples x {traj.size} times)")
        dv = verify_dispersed(vehicle, ctrl, req, spec)
        history.append(HistoryEntry(design_times=tuple(sorted(designs)), failing=0,
                                    binding=None, binding_time=None, deficit=None,
                                    elapsed_s=time.perf_counter() - t_start,
                                    dispersed_failing=dv.k, dispersed_samples=dv.n))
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
            nb = schedule_neighbours(trial, td)
            say(f"design at t = {td:g} s with {len(trial_extra[td])} dispersed vehicle(s)")
            trial[td] = designer.design(td, nb, designs[td][0], extra=trial_extra[td],
                                        deadline=deadline)
        ctrl2 = schedule_controller(req, trial)
        v2 = verify(vehicle, ctrl2, req, vt)   # (continuous: the nominal verdict)
        if np.any(~v2.ok):
            name, k, amount = v2.binding()
            history.append(_entry(trial, v2, t_start))
            note = (f"; the design with dispersed vehicles {[a[0] for a in added]} fails the "
                    f"nominal verification ({deficit_text(name, amount)} at t = {v2.times[k]:g} "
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

