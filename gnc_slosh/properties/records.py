r"""The frozen-time properties as an array record of five sub-records.

:class:`FrozenTimeProperties` holds, for a batch of flight points (the trajectory times
``(n_t,)``; samples x times ``(S, n_t)`` for dispersed vehicles), the sub-records

- :class:`FlightConditions` (``trajectory``): time, axial acceleration and the trajectory values;
- :class:`RigidBody` (``rigid``): :math:`m_B`, its CG and inertia, the whole vehicle's, the
  gimbal station;
- :class:`AeroForces` (``aero``): normal-force and fin-force slopes and their stations;
- :class:`SloshModes` (``slosh``): the tanks' propellant and fill, and the pendula;
- :class:`BendingModes` (``bending``): the bending modes.

Which arrays carry the batch axes is stated in the type of each field (:mod:`.record`:
``PerPoint``, ``PerItem``); the batch
operations ``take``, ``concat``, ``reshape``/``flatten`` and ``tile`` come from
:class:`~gnc_slosh.properties.record.ArrayRecord`.  The flat names of the earlier flat record
(``props.mass``, ``props.slosh_omega``, ``props.bending_names``, ...) are kept as read-only
aliases of the sub-record fields for one release.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Generic, TypeVar, overload

import numpy as np

from ..point import BendingMode, FlightPoint, SloshMode
from .record import ArrayRecord, PerItem, PerPoint

__all__ = ["FlightConditions", "RigidBody", "AeroForces", "SloshModes", "BendingModes",
           "FrozenTimeProperties"]

T = TypeVar("T")


@dataclass(frozen=True, eq=False)
class FlightConditions(ArrayRecord):
    r"""Trajectory values at each point (SI), shape ``batch_shape``.

    Attributes
    ----------
    t : flight time, s.
    accel : :math:`\Gamma = (T-D)/m_{tot}` (or the trajectory's axial_accel), m/s^2.
    velocity, thrust, drag, q_bar, mach, altitude : m/s, N, N, Pa, -, m (drag is
        :math:`T - m_{tot}\Gamma` when the trajectory gives the acceleration).
    """

    t: PerPoint
    accel: PerPoint
    velocity: PerPoint
    thrust: PerPoint
    drag: PerPoint
    q_bar: PerPoint
    mach: PerPoint
    altitude: PerPoint


@dataclass(frozen=True, eq=False)
class RigidBody(ArrayRecord):
    r"""Mass properties at each point (SI; stations from the datum), shape ``batch_shape``.

    Attributes
    ----------
    mass_total : :math:`m_{tot}` = dry + all propellant, kg.
    mass : :math:`m_B` = dry + fixed liquid masses (+ frozen modes), kg.
    x_cg : station of the CG of :math:`m_B`, m.
    x_cg_total : station of the CG of the whole vehicle (pendula at rest), m.
    inertia : :math:`J_B`, pitch inertia of :math:`m_B` about its CG, kg m^2.
    inertia_total : pitch inertia of the whole vehicle about its CG, pendula frozen at rest,
        kg m^2.
    x_tvc : gimbal station, m.
    """

    mass_total: PerPoint
    mass: PerPoint
    x_cg: PerPoint
    x_cg_total: PerPoint
    inertia: PerPoint
    inertia_total: PerPoint
    x_tvc: PerPoint


@dataclass(frozen=True, eq=False)
class AeroForces(ArrayRecord):
    r"""Aerodynamic slopes and stations at each point (SI), shape ``batch_shape``.

    Attributes
    ----------
    normal_force_slope : :math:`N_\alpha = \bar q S C_{N\alpha}`, N/rad.
    x_cp : centre-of-pressure station (``x_cg`` where there is no aero), m.
    fin_force_slope : :math:`\bar q S C_{N\delta}`, N/rad (0 without fins).
    x_fin : fin station, m (0 without fins).
    """

    normal_force_slope: PerPoint
    x_cp: PerPoint
    fin_force_slope: PerPoint
    x_fin: PerPoint


@dataclass(frozen=True, eq=False)
class SloshModes(ArrayRecord):
    """Tank contents and slosh pendula at each point (SI; stations from the datum).

    Per-tank arrays have shape ``batch_shape + (n_tanks,)`` in the order of ``tank_names``;
    per-mode arrays ``batch_shape + (n_slosh,)`` in the order of ``names`` (tanks in file
    order, modes 1..n).  The fields are documented one by one.
    """

    tank_names: tuple[str, ...]
    """The tanks, in file order."""
    propellant_mass: PerItem
    """Propellant in each tank, kg."""
    fill_height: PerItem
    """Liquid height in each tank, m."""
    names: tuple[str, ...]
    """The modes, ``<tank>_<k>``."""
    tank: tuple[str, ...]
    """The tank of each mode."""
    mass: PerItem
    """Pendulum mass, kg (0 where the mode is frozen)."""
    length: PerItem
    """Pendulum length, m."""
    x_hinge: PerItem
    """Hinge station, m."""
    x_mass: PerItem
    """Rest station of the pendulum mass, m."""
    omega: PerItem
    r"""Uncoupled pendulum frequency :math:`\sqrt{\Gamma/L}`, rad/s."""
    damping_ratio: PerItem
    """Damping ratio, -."""
    active: PerItem
    """Whether the mode sloshes (bool).  A mode whose tank is filled below
    ``min_fill_ratio * radius`` is frozen into :math:`m_B` (its mass as a point mass at its
    rest station, so mass, CG and inertia are continuous) and ``mass`` is 0 there; its length
    and hinge are those at the threshold fill (finite)."""


@dataclass(frozen=True, eq=False)
class BendingModes(ArrayRecord):
    """Bending modes at each point, shape ``batch_shape + (n_bend,)`` in the order of ``names``
    (the fields of :class:`~gnc_slosh.BendingMode`, documented one by one)."""

    names: tuple[str, ...]
    """The modes (``bend_<name>`` states)."""
    omega: PerItem
    """Natural frequency, rad/s."""
    damping_ratio: PerItem
    """Structural damping ratio, -."""
    generalized_mass: PerItem
    r"""Generalised mass :math:`\int \phi^2\,dm`, kg."""
    phi_tvc: PerItem
    """Mode displacement at the gimbal, -."""
    sigma_tvc: PerItem
    """Mode slope at the gimbal, 1/m."""
    phi_imu: PerItem
    """Mode displacement at the IMU, -."""
    sigma_imu: PerItem
    """Mode slope at the IMU, 1/m."""


class _Alias(Generic[T]):
    """A read-only alias ``record.name`` of a sub-record field (the flat names, deprecated)."""

    def __init__(self, record: str, name: str) -> None:
        self.record, self.name = record, name
        self.__doc__ = f"Alias of ``{record}.{name}`` (deprecated flat name)."

    @overload
    def __get__(self, obj: None, owner: Any = None) -> _Alias[T]: ...

    @overload
    def __get__(self, obj: object, owner: Any = None) -> T: ...

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        return getattr(getattr(obj, self.record), self.name)


_A = _Alias[np.ndarray]
_N = _Alias[tuple[str, ...]]


@dataclass(frozen=True, eq=False)
class FrozenTimeProperties(ArrayRecord):
    r"""Frozen-time properties of a vehicle at a batch of flight points (SI; stations from the datum).

    The batch shape is that of ``t``: ``(n_t,)`` along a trajectory, ``(S, n_t)`` for ``S``
    dispersed vehicles.  Batch operations (``take``, ``concat``, ``reshape``, ``flatten``,
    ``tile`` of :class:`~gnc_slosh.properties.record.ArrayRecord`) act on every batch array
    of the sub-records and keep the
    names, the source and ``x_extent``.

    Attributes
    ----------
    source : str
        The vehicle file.
    trajectory : FlightConditions
        ``t``, ``accel``, ``velocity``, ``thrust``, ``drag``, ``q_bar``, ``mach``, ``altitude``.
    rigid : RigidBody
        ``mass_total``, ``mass``, ``x_cg``, ``x_cg_total``, ``inertia``, ``inertia_total``,
        ``x_tvc``.
    aero : AeroForces
        ``normal_force_slope``, ``x_cp``, ``fin_force_slope``, ``x_fin``.
    slosh : SloshModes
        ``tank_names``, ``propellant_mass``, ``fill_height`` per tank; ``names``, ``tank``,
        ``mass``, ``length``, ``x_hinge``, ``x_mass``, ``omega``, ``damping_ratio``,
        ``active`` per mode.
    bending : BendingModes
        ``names``, ``omega``, ``damping_ratio``, ``generalized_mass``, ``phi_tvc``,
        ``sigma_tvc``, ``phi_imu``, ``sigma_imu`` per mode.
    x_extent : tuple of float or None
        Stations of the vehicle's ends, m.

    Notes
    -----
    Deprecated (kept for one release, no warning): the flat names of the earlier flat record
    read the sub-record fields: ``t, accel, velocity, thrust, drag, q_bar, mach, altitude``
    (``trajectory.*``); ``mass_total, mass, x_cg, x_cg_total, inertia, inertia_total, x_tvc``
    (``rigid.*``); ``normal_force_slope, x_cp, fin_force_slope, x_fin`` (``aero.*``);
    ``tank_names, propellant_mass, fill_height`` and ``slosh_<f>`` (``slosh.<f>``; the mode
    names ``slosh_names`` and their tanks ``slosh_tank``); ``bending_<f>`` (``bending.<f>``,
    ``bending_names``).
    """

    source: str
    trajectory: FlightConditions
    rigid: RigidBody
    aero: AeroForces
    slosh: SloshModes
    bending: BendingModes
    x_extent: tuple[float, float] | None = None

    # the flat names (deprecated aliases, one release)
    t = _A("trajectory", "t")
    accel = _A("trajectory", "accel")
    velocity = _A("trajectory", "velocity")
    thrust = _A("trajectory", "thrust")
    drag = _A("trajectory", "drag")
    q_bar = _A("trajectory", "q_bar")
    mach = _A("trajectory", "mach")
    altitude = _A("trajectory", "altitude")
    mass_total = _A("rigid", "mass_total")
    mass = _A("rigid", "mass")
    x_cg = _A("rigid", "x_cg")
    x_cg_total = _A("rigid", "x_cg_total")
    inertia = _A("rigid", "inertia")
    inertia_total = _A("rigid", "inertia_total")
    x_tvc = _A("rigid", "x_tvc")
    normal_force_slope = _A("aero", "normal_force_slope")
    x_cp = _A("aero", "x_cp")
    fin_force_slope = _A("aero", "fin_force_slope")
    x_fin = _A("aero", "x_fin")
    tank_names = _N("slosh", "tank_names")
    propellant_mass = _A("slosh", "propellant_mass")
    fill_height = _A("slosh", "fill_height")
    slosh_names = _N("slosh", "names")
    slosh_tank = _N("slosh", "tank")
    slosh_mass = _A("slosh", "mass")
    slosh_length = _A("slosh", "length")
    slosh_x_hinge = _A("slosh", "x_hinge")
    slosh_x_mass = _A("slosh", "x_mass")
    slosh_omega = _A("slosh", "omega")
    slosh_damping_ratio = _A("slosh", "damping_ratio")
    slosh_active = _A("slosh", "active")
    bending_names = _N("bending", "names")
    bending_omega = _A("bending", "omega")
    bending_damping_ratio = _A("bending", "damping_ratio")
    bending_generalized_mass = _A("bending", "generalized_mass")
    bending_phi_tvc = _A("bending", "phi_tvc")
    bending_sigma_tvc = _A("bending", "sigma_tvc")
    bending_phi_imu = _A("bending", "phi_imu")
    bending_sigma_imu = _A("bending", "sigma_imu")

    def __len__(self) -> int:
        return self.trajectory.t.size

    def flight_point(self, i: int) -> FlightPoint:
        """The :class:`~gnc_slosh.FlightPoint` at index ``i`` (active slosh modes only).

        Parameters
        ----------
        i : int
            Index into the time axis (:attr:`t`).

        Returns
        -------
        FlightPoint
            The frozen-time flight condition at ``t[i]``, SI units; slosh modes inactive at
            that time (empty tank, no acceleration) are left out.
        """
        s, b, r, a, tr = self.slosh, self.bending, self.rigid, self.aero, self.trajectory
        slosh = tuple(
            SloshMode(mass=float(s.mass[i, k]), length=float(s.length[i, k]),
                      x_hinge=float(s.x_hinge[i, k]),
                      damping_ratio=float(s.damping_ratio[i, k]), name=s.names[k])
            for k in range(len(s.names)) if s.active[i, k])
        bending = tuple(
            BendingMode(omega=float(b.omega[i, k]), damping_ratio=float(b.damping_ratio[i, k]),
                        generalized_mass=float(b.generalized_mass[i, k]),
                        phi_tvc=float(b.phi_tvc[i, k]), sigma_tvc=float(b.sigma_tvc[i, k]),
                        phi_imu=float(b.phi_imu[i, k]), sigma_imu=float(b.sigma_imu[i, k]),
                        name=name)
            for k, name in enumerate(b.names))
        return FlightPoint(
            t=float(tr.t[i]), mass=float(r.mass[i]), x_cg=float(r.x_cg[i]),
            inertia=float(r.inertia[i]), accel=float(tr.accel[i]),
            velocity=float(tr.velocity[i]), thrust=float(tr.thrust[i]),
            x_tvc=float(r.x_tvc[i]), normal_force_slope=float(a.normal_force_slope[i]),
            x_cp=float(a.x_cp[i]), fin_force_slope=float(a.fin_force_slope[i]),
            x_fin=float(a.x_fin[i]), slosh=slosh, bending=bending, x_extent=self.x_extent)

    def as_columns(self) -> dict[str, np.ndarray]:
        """The properties as a flat table of columns.

        Returns
        -------
        dict of str to ndarray
            ``{column name: (n_t,) array}``, with the SI unit in each name
            (``"mass [kg]"``, ``"slosh_omega:<mode> [rad/s]"``, ...).
        """
        units = dict(t="s", mass_total="kg", mass="kg", x_cg="m", x_cg_total="m",
                     inertia="kg m^2", inertia_total="kg m^2", accel="m/s^2", velocity="m/s",
                     thrust="N", drag="N", q_bar="Pa", mach="-", altitude="m",
                     normal_force_slope="N/rad", x_cp="m", fin_force_slope="N/rad")
        cols = {f"{k} [{u}]": getattr(self, k) for k, u in units.items()}
        s = self.slosh
        for j, tank in enumerate(s.tank_names):
            cols[f"propellant_mass:{tank} [kg]"] = s.propellant_mass[:, j]
            cols[f"fill_height:{tank} [m]"] = s.fill_height[:, j]
        per_mode = dict(mass="kg", omega="rad/s", length="m", x_hinge="m", x_mass="m",
                        damping_ratio="-")
        for k, name in enumerate(s.names):
            for f, u in per_mode.items():
                cols[f"slosh_{f}:{name} [{u}]"] = getattr(s, f)[:, k]
        for k, name in enumerate(self.bending.names):
            cols[f"bending_omega:{name} [rad/s]"] = self.bending.omega[:, k]
        return cols
