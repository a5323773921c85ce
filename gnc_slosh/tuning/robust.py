r"""Robustness of ``gnc-slosh tune`` to the bending frequency: the scaled vehicles and their
worst case.

With ``[design] bending_frequency_scales = [s_1, ..., s_k]`` the tune designs and verifies
the vehicle with every bending frequency multiplied by each :math:`s_i`
(:func:`scaled_vehicle`, the vehicle description's ``[[bending]]`` tables; the damping ratio
and the mode shapes are kept, so the scaled mode is the nominal one retuned:
:math:`\omega_b \to s\,\omega_b`, the modal equation
:math:`\ddot\eta + 2\zeta s\omega_b\dot\eta + s^2\omega_b^2\eta = \phi_{tvc} F/m_g`).  The
designer adds their design models to the hard loop constraints; the engine verifies the
scaled vehicles on the grid of the verification times (:func:`verify_bending`) once the
nominal one holds continuously, and reports the worst case over the bending frequency
(:class:`BendingWorstCase`): per requirement the largest deficit and the scale and time where
it occurs.  ``[design] bending_corner`` scales other fields of the scaled vehicles' bending
tables as well (a corner of a dispersion box: lower damping, larger mode deflection and
slope), so that the robust design covers more than the frequency.  The scaled vehicles are
checked on the grid only (the continuous verification of
each would multiply its cost): what holds between the grid points is stated for the nominal
vehicle only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .deficits import SCALES
from .verification import Verification, verify

if TYPE_CHECKING:
    from ..description.controller import Controller
    from ..description.requirements import TuneRequirements
    from ..description.vehicle import Vehicle

__all__ = ["scaled_vehicle", "scaled_vehicles", "corner_vehicles", "BendingWorstCase",
           "verify_bending"]


def scaled_vehicle(vehicle: Vehicle, scale: float,
                   corner: Mapping[str, float] | None = None) -> Vehicle:
    """The vehicle with every bending frequency multiplied by ``scale``.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (with at least one ``[[bending]]`` mode).
    scale : float
        Frequency scale, > 0.
    corner : mapping of str to float, optional
        Scales of other fields of every bending table (``[design] bending_corner``: e.g.
        ``{"damping_ratio": 0.5, "phi_tvc": 1.2, "sigma_imu": 1.2}``).

    Returns
    -------
    Vehicle
        Same description, ``omega`` of each bending table times ``scale``, the fields of
        ``corner`` times theirs (the others kept).

    Raises
    ------
    InputError
        A vehicle without bending modes, a non-positive scale.
    """
    if not vehicle.bending:
        raise InputError(vehicle.source, "bending", "[]", "bending_frequency_scales needs a "
                         "vehicle with [[bending]] modes")
    if not (np.isfinite(scale) and scale > 0):
        raise InputError("scaled_vehicle", "scale", scale, "must be a number > 0")
    more = dict(corner or {})
    tables = tuple(dataclasses.replace(
        b, omega=np.asarray(b.omega) * float(scale),
        **{k: np.asarray(getattr(b, k)) * float(x) for k, x in more.items()})
        for b in vehicle.bending)
    return dataclasses.replace(vehicle, bending=tables)


def scaled_vehicles(vehicle: Vehicle, req: TuneRequirements) -> list:
    """``(scale, scaled vehicle)`` for each of the requirements' bending-frequency scales.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    req : TuneRequirements
        The requirements (``design.bending_frequency_scales``).

    Returns
    -------
    list of (float, Vehicle)
        Empty without scales.

    Raises
    ------
    InputError
        Scales given for a vehicle without bending modes (naming the requirements file).
    """
    scales = req.design.bending_frequency_scales
    _needs_bending(vehicle, req, "bending_frequency_scales", list(scales))
    corner = req.design.bending_corner
    return [(s, scaled_vehicle(vehicle, s, corner)) for s in scales]


def corner_vehicles(vehicle: Vehicle, req: TuneRequirements) -> list:
    """``(scale, corner vehicle)`` for each of the requirements' ``[design] corners``.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    req : TuneRequirements
        The requirements (``design.corners``).

    Returns
    -------
    list of (float, Vehicle)
        Empty without corners.

    Raises
    ------
    InputError
        Corners given for a vehicle without bending modes (naming the requirements file).
    """
    corners = req.design.corners
    _needs_bending(vehicle, req, "corners", [dict(c) for c in corners])
    return [(c["scale"], scaled_vehicle(vehicle, c["scale"],
                                        {k: x for k, x in c.items() if k != "scale"}))
            for c in corners]


def _needs_bending(vehicle: Vehicle, req: TuneRequirements, field: str, given: list) -> None:
    """Refuse ``[design] <field>`` (non-empty ``given``) on a vehicle without bending modes."""
    if given and not vehicle.bending:
        raise InputError(req.source, f"design.{field}", given,
                         f"the vehicle {vehicle.source} has no [[bending]] modes to scale")


def _union(dicts) -> list:
    """The keys of several dicts, each once, in the order first met."""
    return list(dict.fromkeys(k for d in dicts for k in d))


@dataclass(frozen=True, eq=False)
class BendingWorstCase:
    """The scaled vehicles' verifications and their worst case over the bending frequency.

    Attributes
    ----------
    scales : tuple of float
        The bending-frequency scale of each vehicle (a corner repeats its scale).
    verifications : tuple of Verification
        One per vehicle, on the grid of the verification times.
    labels : tuple of str
        One per vehicle: ``"x0.85"`` for a frequency-scaled vehicle, ``"corner x1.15
        (damping_ratio x0.5, ...)"`` for a ``[design] corners`` one (default: from the
        scales).
    corners : int
        How many of the vehicles, the last ones, are ``[design] corners``.
    """

    scales: tuple
    verifications: tuple
    labels: tuple = ()
    corners: int = 0

    def label(self, i: int) -> str:
        """The ``i``-th vehicle's label.

        Parameters
        ----------
        i : int
            Index into ``scales`` and ``verifications``.

        Returns
        -------
        str
            ``labels[i]``, else ``"x<scale>"``.
        """
        return self.labels[i] if self.labels else f"x{self.scales[i]:g}"

    @property
    def ok(self) -> bool:
        """Every requirement met at every verified time of every scaled vehicle."""
        return all(bool(v.ok.all()) for v in self.verifications)

    def combined(self) -> Verification:
        """One verification whose deficits are the largest over the vehicles at each time
        (each band gain the largest over the vehicles held to that band; the stack and
        crossovers of the first vehicle; the engine refines on it).

        Returns
        -------
        Verification
        """
        first = self.verifications[0]
        deficits = {k: np.max([v.deficits[k] for v in self.verifications if k in v.deficits],
                              axis=0)
                    for k in _union(v.deficits for v in self.verifications)}
        bands = {k: np.max([v.band_gain_db[k] for v in self.verifications
                            if k in v.band_gain_db], axis=0)
                 for k in _union(v.band_gain_db for v in self.verifications)}
        return Verification(stack=first.stack, deficits=deficits, band_gain_db=bands,
                            crossover=first.crossover, continuous=None)

    def worst(self) -> dict:
        """Per requirement, the worst case over the scales and times.

        Returns
        -------
        dict of str to dict
            ``{requirement: {"deficit", "scale", "time"}}`` (deficit in
            ``gnc_slosh.tuning.UNITS``; > 0 missed; ``"vehicle"`` its label); margins add
            ``"value"``, the achieved
            margin there (``gain_margin_upper_db``, ``gain_margin_lower_db`` (dB),
            ``phase_margin_deg``, ``delay_margin`` (s), ``disk_margin``), band gains the
            largest band gain ``"value"`` (dB).
        """
        field = {"gain_margin_upper": "gain_margin_upper_db",
                 "gain_margin_lower": "gain_margin_lower_db",
                 "phase_margin": "phase_margin_deg", "delay_margin": "delay_margin",
                 "disk_margin": "disk_margin"}
        out = {}
        for key in _union(v.deficits for v in self.verifications):
            # (n_scales, N); -inf where a vehicle is not held to the requirement (a corner,
            # margins only)
            d = np.array([v.deficits[key] if key in v.deficits
                          else np.full(v.times.shape, -np.inf) for v in self.verifications])
            i, k = np.unravel_index(int(np.argmax(d)), d.shape)
            v = self.verifications[i]
            row = {"deficit": float(d[i, k]), "scale": float(self.scales[i]),
                   "vehicle": self.label(int(i)), "time": float(v.times[k])}
            base = key.split(":")[0]
            if base in field:
                row["value"] = float(np.asarray(getattr(v.stack, field[base]))[k])
            elif base == "gain_band":
                row["value"] = float(v.band_gain_db[key.split(":", 1)[1]][k])
            out[key] = row
        return out

    def binding(self) -> tuple:
        """The binding requirement over the scaled vehicles: the largest scaled deficit.

        Returns
        -------
        tuple
            ``(requirement, vehicle label, time, deficit)``.
        """
        rows = self.worst()
        key = max(rows, key=lambda k: rows[k]["deficit"] / SCALES[k.split(":")[0]])
        r = rows[key]
        return key, r["vehicle"], r["time"], r["deficit"]


def verify_bending(vehicle: Vehicle, ctrl: Controller, req: TuneRequirements,
                   times: ArrayLike | None = None) -> BendingWorstCase | None:
    """Verify the scaled vehicles of the requirements on the grid ``times``.

    Parameters
    ----------
    vehicle : Vehicle
        The nominal vehicle.
    ctrl : Controller
        The scheduled controller.
    req : TuneRequirements
        The requirements (``design.bending_frequency_scales``).
    times : array_like, optional
        Grid, s (default the trajectory times).

    Returns
    -------
    BendingWorstCase or None
        None without scales and corners.

    Notes
    -----
    Each scaled vehicle by :func:`gnc_slosh.tuning.verify` with ``continuous=False``: the
    margins engine at the given times (exact delay), the band peaks refined in frequency; its
    cost is that of one grid verification per scale.  With ``[design] robust_bands =
    false`` the scaled vehicles are checked on the margins only (no bands, no crossover
    range); the ``[design] corners`` vehicles follow them (margins only), their scales
    repeated in ``scales``.
    """
    margins_only = dataclasses.replace(req, gain_bands=(), crossover=None)
    pairs = [(s, v, req if req.design.robust_bands else margins_only)
             for s, v in scaled_vehicles(vehicle, req)]
    labels = [f"x{s:g}" for s, _, _ in pairs]
    pairs += [(s, v, margins_only) for s, v in corner_vehicles(vehicle, req)]
    labels += ["corner x{:g} ({})".format(c["scale"], ", ".join(
        f"{k} x{x:g}" for k, x in c.items() if k != "scale")) for c in req.design.corners]
    if not pairs:
        return None
    return BendingWorstCase(scales=tuple(s for s, _, _ in pairs),
                            verifications=tuple(verify(v, ctrl, r, times, continuous=False)
                                                for _, v, r in pairs),
                            labels=tuple(labels), corners=len(req.design.corners))
