r"""The warm-start schedule of ``gnc-slosh tune`` (``[design] start``): an existing controller's
parameters at each design time.

A retune (new requirements, a corrected vehicle, a robust design over a dispersion box's
corner) from a controller that already verifies starts every design point in that
controller's design family: the parameters of neighbouring points then stay close and the
interpolated schedule between them is that of one family (issue 28: two neighbouring designs
of different families interpolate to a controller that need not stabilise).  The parameters
are those of :func:`gnc_slosh.synthesis.schedule.attitude_block`:
:math:`(-K_\theta, -K_{\dot\theta})` then :math:`(\ln\omega_z, \ln\zeta_z, \ln\omega_p,
\ln\zeta_p)` of each section, the inverse of
:func:`gnc_slosh.synthesis.schedule.scheduled_controller`; the controller's schedule is
interpolated linearly in time (as flown), which is linear in the gains and in the section
frequencies and damping ratios, not in their logarithms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..description.controller import load_controller
from ..errors import InputError
from ..synthesis.schedule import section_bounds

if TYPE_CHECKING:
    from ..description.controller import Controller
    from ..description.requirements import TuneRequirements
    from ..description.vehicle import Vehicle

__all__ = ["StartSchedule", "start_schedule"]


@dataclass(frozen=True, eq=False)
class StartSchedule:
    """An existing controller as warm starts of the design points.

    Attributes
    ----------
    controller : Controller
        The controller (gains and ``sections`` second-order sections).
    bounds : tuple of ndarray
        Parameter bounds of the design (:func:`~gnc_slosh.synthesis.schedule.section_bounds`):
        the warm starts are clipped into them.
    """

    controller: Controller
    bounds: tuple

    def theta(self, t: float) -> np.ndarray:
        """Parameters of the attitude block at ``t``.

        Parameters
        ----------
        t : float
            Design time inside the controller's schedule, s.

        Returns
        -------
        ndarray, shape (2 + 4 sections,)
            Inside :attr:`bounds`.
        """
        g = self.controller.gains.at(float(t))
        parts = [np.array([-g[0], -g[1]])] + [np.log(f.at(float(t)))
                                              for f in self.controller.filters]
        return np.clip(np.concatenate(parts), *self.bounds)


def start_schedule(req: TuneRequirements, vehicle: Vehicle) -> StartSchedule | None:
    """The requirements' ``[design] start`` controller, checked against the tune's structure.

    Parameters
    ----------
    req : TuneRequirements
        The requirements (``design.start``, ``structure.sections``).
    vehicle : Vehicle
        The vehicle (its trajectory must lie inside the controller's schedule).

    Returns
    -------
    StartSchedule or None
        None without ``design.start``.

    Raises
    ------
    InputError
        (Naming the requirements file and ``design.start``.) An unreadable or invalid
        controller file, drift gains (not part of the tuned structure), filters that are not
        ``sections`` second-order sections of kind ``"section"`` with finite zeros, damped
        numerators, or a schedule that does not cover the trajectory.
    """
    path = req.design.start
    if path is None:
        return None
    field, where = "design.start", str(path)
    try:
        ctrl = load_controller(path)
    except InputError as exc:
        raise InputError(req.source, field, where,
                         f"the start controller is not valid: {exc}") from None
    n = req.structure.sections
    kinds = [f.kind for f in ctrl.filters]
    if kinds != ["section"] * n:
        raise InputError(req.source, field, where,
                         f"the start controller's filters are {kinds or 'none'}: the tune's "
                         f"structure needs {n} filter(s) of kind 'section' ([structure] "
                         "sections)")
    if np.any(ctrl.gains.drift != 0) or np.any(ctrl.gains.drift_rate != 0):
        raise InputError(req.source, field, where, "the start controller has drift gains, "
                         "which the tuned structure does not have")
    for i, f in enumerate(ctrl.filters):
        if np.any(f.zeta_zero <= 0):
            raise InputError(req.source, field, where,
                             f"filters[{i}].zeta_zero has {float(np.min(f.zeta_zero)):g}: a "
                             "tuned section's numerator damping is > 0")
    traj = np.asarray(vehicle.trajectory.t, float)
    spans = [ctrl.gains.span] + [(float(f.time[0]), float(f.time[-1])) for f in ctrl.filters
                                 if f.time is not None]
    t0, t1 = max(a for a, _ in spans), min(b for _, b in spans)
    if traj[0] < t0 - 1e-9 or traj[-1] > t1 + 1e-9:
        raise InputError(req.source, field, where,
                         f"the start controller's schedule [{t0:g}, {t1:g}] s does not cover "
                         f"the trajectory [{traj[0]:g}, {traj[-1]:g}] s")
    bounds = section_bounds(n, req.structure.omega_max, req.structure.zeta_max,
                            req.structure.zeta_min)
    return StartSchedule(ctrl, bounds)
