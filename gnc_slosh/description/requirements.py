r"""Tuning requirements: what ``gnc-slosh tune`` designs a scheduled controller for.

A requirements TOML file (example: ``gnc_slosh/data/vehicles/expendable_requirements.toml``)::

    name = "XS-1: 6 dB / 30 deg, bending mode gain-stabilised"

    [margins]                    # at the plant input delta_tvc, at every trajectory time
    gain_margin_upper_db = 6.0   # dB
    gain_margin_lower_db = 6.0   # dB, magnitude of the lower margin (GM- <= -6 dB)
    phase_margin_deg = 30.0      # deg
    disk_margin = 0.0            # alpha, optional
    delay_margin = 0.0           # s, optional (designed for: the Nichols region's lag side
                                 # widens as max(PM, omega delay_margin), synthesis.loopshape)

    [crossover]                  # optional: every gain crossover inside [omega_min, omega_max]
    omega_min = 0.5              # rad/s
    omega_max = 10.0

    [[gain_stabilisation]]       # optional, repeatable: |L(j omega)| <= max_gain_db on a band
    name = "bending 1"
    omega_min = 14.0             # rad/s
    omega_max = 40.0
    max_gain_db = -6.0           # dB

    [structure]                  # -F_1...F_n (K_theta theta_imu + K_rate theta_dot_imu)
    sections = 2                 # unit-DC-gain second-order sections (0..3)

    [hardware]                   # servo and delay the design assumes (copied to the controller;
                                 # gnc_slosh.description.Servo, the bounds of a controller file)
    actuator_omega = 70.0        # rad/s
    actuator_damping_ratio = 0.7
    delay = 0.02                 # s

    [design]
    times = "auto"               # or a list of design times, s
    initial_points = 3
    max_points = 20
    time_limit = 1800.0          # s, wall clock
    bending_frequency_scales = [0.85, 1.15]   # optional: robust to the bending frequency
    bending_corner = {damping_ratio = 0.5}    # optional: with other bending fields scaled
    corners = [{scale = 1.15, damping_ratio = 0.5}]   # optional: margins-only corner vehicles
    start = "expendable_nominal_tuned_controller"   # optional: warm start from a schedule

The accepted keys, their units and rules are listed in :mod:`gnc_slosh.description.schema`
(and in the generated file-format reference).  Every value error names the file, the field
and the value.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._compare import ArrayEq
from ..errors import InputError
from .bundled import bundled_path
from ._fields import Check, FrozenDict, Table, freeze, read_toml, set_fields
from .margin_requirements import MarginRequirements
from .schema import keys
from .servo import HARDWARE_KEYS, Servo

#: Bending fields a ``[design] bending_corner`` may scale (those of a ``[[bending]]`` table).
BENDING_CORNER_FIELDS = ("damping_ratio", "generalized_mass", "phi_tvc", "sigma_tvc", "phi_imu",
                         "sigma_imu")

__all__ = ["BENDING_CORNER_FIELDS", "MarginGoals", "GainBand", "TuneStructure", "DesignOptions",
           "TuneRequirements", "load_requirements", "requirements_from_dict"]


def _is_number(v) -> bool:
    """A bare number (not a list)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _corner_scale(c: Check, name: str, x, lo: float, hi: float, what: str) -> float:
    if _is_number(x):
        x = float(x)
    if not (isinstance(x, float) and math.isfinite(x) and lo <= x <= hi):
        c.fail(name, x, f"must be {what} in [{lo:g}, {hi:g}]")
    return x


def _corners(c: Check, given) -> tuple:
    """The ``[design] corners`` list, validated: each a table with ``scale`` and bending
    fields."""
    if isinstance(given, (str, Mapping)) or not isinstance(given, (list, tuple)):
        c.fail("corners", given, "must be a list of tables, e.g. [{scale = 1.15, "
               "damping_ratio = 0.5, phi_tvc = 1.2, sigma_imu = 1.2}]")
    if len(given) > 4:
        c.fail("corners", len(given), "at most 4 corners (each adds the design models of one "
               "vehicle)")
    out: list[dict] = []
    for j, corner in enumerate(given):
        name = f"corners[{j}]"
        if not isinstance(corner, Mapping):
            c.fail(name, corner, "must be a table, e.g. {scale = 1.15, damping_ratio = 0.5}")
        if "scale" not in corner:
            c.fail(f"{name}.scale", None, "missing: the bending-frequency scale of the corner")
        fields = {"scale": _corner_scale(c, f"{name}.scale", corner["scale"], 0.5, 2.0,
                                         "a scale of the nominal bending frequency")}
        for k, x in corner.items():
            if k == "scale":
                continue
            if k not in BENDING_CORNER_FIELDS:
                c.fail(f"{name}.{k}", x, "not a bending field (one of scale, "
                       f"{', '.join(BENDING_CORNER_FIELDS)})")
            fields[k] = _corner_scale(c, f"{name}.{k}", x, 0.1, 10.0, "a scale")
        if all(x == 1.0 for x in fields.values()):
            c.fail(name, dict(corner), "is the nominal vehicle (every scale 1): not a corner")
        if fields in out:
            c.fail(name, dict(corner), f"repeats corners[{out.index(fields)}]")
        out.append(fields)
    return tuple(freeze(f) for f in out)


def _below(obj, c: Check, **limits) -> None:
    """Check and store the fields of ``obj`` named in ``limits``: numbers in [0, limit)."""
    for k, hi in limits.items():
        v = c.number(k, getattr(obj, k), nonnegative=True)
        if not v < hi:
            c.fail(k, v, f"must be below {hi:g}")
        set_fields(obj, **{k: v})


#: The ``[margins]`` of a requirements file: the one margin-requirement type
#: (:class:`~gnc_slosh.description.MarginRequirements`).
MarginGoals = MarginRequirements

#: Largest phase margin ``gnc-slosh tune`` designs for (its Nichols exclusion region), deg.
TUNE_MAX_PHASE_MARGIN_DEG = 90.0


@dataclass(frozen=True)
class GainBand:
    """Gain stabilisation: :math:`|L(j\\omega)| \\le` ``max_gain_db`` for ``omega_min <= omega
    <= omega_max`` (rad/s)."""

    omega_min: float
    omega_max: float
    max_gain_db: float
    name: str = ""

    def __post_init__(self):
        c = Check(f"GainBand({self.name!r})")
        c.string("name", self.name)
        lo = c.number("omega_min", self.omega_min, positive=True, bound="frequency")
        hi = c.number("omega_max", self.omega_max, positive=True, bound="frequency")
        if not hi > lo:
            c.fail("omega_max", hi, f"must be above omega_min = {lo:g} rad/s")
        g = c.number("max_gain_db", self.max_gain_db)
        if not g < 0:
            c.fail("max_gain_db", g, "must be negative (a gain-stabilised band has |L| < 1)")
        set_fields(self, omega_min=lo, omega_max=hi, max_gain_db=g)


@dataclass(frozen=True)
class DispersionOptions:
    """Dispersed vehicles in the tune run (see the schema section ``requirements.dispersions``).

    Attributes
    ----------
    path : pathlib.Path
        The dispersion file.
    design_samples : int
        Worst failing samples added to the design set per round.
    rounds : int
        Design rounds with dispersed samples.
    """

    path: Path
    design_samples: int = 2
    rounds: int = 2

    def __post_init__(self):
        c = Check("DispersionOptions")
        set_fields(self, path=Path(self.path),
                   design_samples=c.integer("design_samples", self.design_samples, minimum=0,
                                            maximum=20),
                   rounds=c.integer("rounds", self.rounds, minimum=0, maximum=10))


@dataclass(frozen=True)
class TuneStructure:
    """Controller structure: ``sections`` unit-DC-gain second-order sections after the PD
    (:func:`gnc_slosh.synthesis.schedule.attitude_block`), their largest frequency
    ``omega_max`` (rad/s), their largest and smallest damping ratio ``zeta_max`` and
    ``zeta_min`` (a floor on the notch damping: a broad notch is robust to the frequency of
    the mode it attenuates, a deep narrow one only at its own)."""

    sections: int = 2
    omega_max: float = 400.0
    zeta_max: float = 20.0
    zeta_min: float = 1e-4

    def __post_init__(self):
        c = Check("TuneStructure")
        set_fields(self, sections=c.integer("sections", self.sections, minimum=0, maximum=3),
                   omega_max=c.number("omega_max", self.omega_max, positive=True,
                                      maximum=(1e6, "faster than any flight filter")),
                   zeta_max=c.number("zeta_max", self.zeta_max, positive=True,
                                     maximum=(1e3, "not a usable section")),
                   zeta_min=c.number("zeta_min", self.zeta_min, positive=True,
                                     maximum=(1.0, "a floor on the notch damping")))
        if not self.zeta_min < self.zeta_max:
            c.fail("zeta_min", self.zeta_min, f"must be below zeta_max = {self.zeta_max:g}")


def Hardware(actuator_omega: float, actuator_damping_ratio: float | None = None,
             delay: float = 0.0) -> Servo:
    """Deprecated: the servo of a requirements file is a :class:`~gnc_slosh.description.Servo`.

    Parameters
    ----------
    actuator_omega : float
        Servo natural frequency, rad/s.
    actuator_damping_ratio : float or None
        Servo damping ratio (None: first order).
    delay : float
        Loop delay, s.

    Returns
    -------
    Servo
        ``Servo(actuator_omega, actuator_damping_ratio, delay=delay)``.
    """
    warnings.warn("gnc_slosh.description.requirements.Hardware is deprecated: use "
                  "gnc_slosh.description.Servo(omega, damping_ratio, delay=...)",
                  DeprecationWarning, stacklevel=2)
    return Servo(actuator_omega, actuator_damping_ratio, delay=delay)


def _hardware(tab: Table) -> Servo:
    """``[hardware]``: the servo (``actuator_omega``, ``actuator_damping_ratio``) and ``delay``,
    errors named by their file keys (:data:`~gnc_slosh.description.servo.HARDWARE_KEYS`)."""
    tab.check_keys(keys("requirements.hardware"))
    return tab.build(Servo, HARDWARE_KEYS, omega=tab.get("actuator_omega"),
                     damping_ratio=tab.get("actuator_damping_ratio", None),
                     delay=tab.get("delay", 0.0))


@dataclass(frozen=True, eq=False)
class DesignOptions(ArrayEq):
    """Design points and options (see the schema section ``requirements.design``).

    Attributes
    ----------
    times : ndarray or None
        Fixed design times, s; None for "auto".
    initial_points, max_points, starts, max_iter : int
    time_limit : float
        Wall-clock limit, s.
    design_margin_db, design_margin_deg : float
        Tightening of the gain (dB) and phase (deg) goals in the design constraints, so that
        the verification on the exact loop passes.
    omega_n, bandwidth : float
        Start PD natural frequency and complementary-sensitivity weight corner, rad/s.
    verify_step : float
        The verification also runs between the trajectory times, every ``verify_step`` s
        (0: at the trajectory times only), s.
    bending_frequency_scales : tuple of float
        Robust design over the bending frequency: at each design point the design models
        with every bending frequency multiplied by each scale join the loop constraints, and
        the tune verifies the scaled vehicles too (empty: the nominal frequency only), -.
    bending_corner : mapping of str to float
        Scales of other bending fields (``BENDING_CORNER_FIELDS``: damping ratio, mode
        deflections and slopes, generalised mass) applied to every scaled vehicle: the
        corner of a dispersion box the robust design covers (empty: none), -.
    corners : tuple of mapping of str to float
        Corners of a dispersion box, each one more robust design vehicle held to the margins
        only (not the bands or the crossover range: the mode may be phase-stabilised there):
        ``scale`` (the bending-frequency scale, required) and scales of other bending fields
        (``BENDING_CORNER_FIELDS``); empty: none.
    robust_bands : bool
        The scaled vehicles must meet the gain-stabilised bands (and the crossover range) as
        well as the margins (True), or the margins only (False: there the bending mode may
        be phase-stabilised, which is what the dispersed margin verdicts require).
    start : pathlib.Path or None
        A controller file whose schedule, evaluated at each design time, is the first warm
        start of that design point (a retune from a flown or earlier design: every point
        starts in that schedule's design family); None: the neighbouring designs only.
    """

    times: np.ndarray | None = None
    initial_points: int = 3
    max_points: int = 20
    time_limit: float = 1800.0
    starts: int = 2
    max_iter: int = 200
    design_margin_db: float = 0.5
    design_margin_deg: float = 2.0
    omega_n: float = 2.0
    bandwidth: float = 8.0
    verify_step: float = 0.0
    bending_frequency_scales: tuple = ()
    bending_corner: FrozenDict = field(default_factory=FrozenDict)
    robust_bands: bool = True
    corners: tuple = ()
    start: Path | None = None

    def __post_init__(self):
        c = Check("DesignOptions")
        set_fields(self, corners=_corners(c, self.corners))
        if not isinstance(self.robust_bands, (bool, np.bool_)):
            c.fail("robust_bands", self.robust_bands, "must be true or false")
        set_fields(self, robust_bands=bool(self.robust_bands))
        if self.start is not None:
            if not isinstance(self.start, (str, Path)) or not str(self.start):
                c.fail("start", self.start, "must be a controller file (a path or a bundled "
                       "controller name)")
            set_fields(self, start=Path(self.start))
        corner = self.bending_corner
        if not isinstance(corner, Mapping):
            c.fail("bending_corner", corner, "must be a table of bending fields and scales, "
                   "e.g. {damping_ratio = 0.5, phi_tvc = 1.2, sigma_imu = 1.2}")
        for k, x in corner.items():
            if k not in BENDING_CORNER_FIELDS:
                c.fail(f"bending_corner.{k}", x, "not a bending field (one of "
                       f"{', '.join(BENDING_CORNER_FIELDS)})")
            if _is_number(x):
                x = float(x)
            if not (isinstance(x, float) and math.isfinite(x) and 0.1 <= x <= 10.0):
                c.fail(f"bending_corner.{k}", x, "must be a scale in [0.1, 10]")
        set_fields(self, bending_corner=freeze({k: float(x) for k, x in corner.items()}))
        given = self.bending_frequency_scales
        if _is_number(given) or isinstance(given, str):
            c.fail("bending_frequency_scales", given, "must be a list of scales, e.g. "
                   "[0.85, 1.15]")
        scales = c.array("bending_frequency_scales", list(given), positive=True) \
            if len(given) else np.zeros(0)
        if np.any((scales < 0.5) | (scales > 2.0)):
            k = int(np.flatnonzero((scales < 0.5) | (scales > 2.0))[0])
            c.fail(f"bending_frequency_scales[{k}]", float(scales[k]),
                   "must be in [0.5, 2] (a scale of the nominal bending frequency)")
        if scales.size > 4:
            c.fail("bending_frequency_scales", [float(x) for x in scales],
                   "at most 4 scales (each adds the design models of one vehicle)")
        if np.unique(scales).size < scales.size or (np.any(scales == 1.0) and not corner):
            c.fail("bending_frequency_scales", [float(x) for x in scales],
                   "scales must differ from each other and from 1 (the nominal vehicle is "
                   "always designed for; 1 only with a bending_corner)")
        if corner and not scales.size:
            c.fail("bending_corner", dict(corner), "applies to the bending_frequency_scales' "
                   "vehicles: give the scales too (1 for the nominal frequency)")
        set_fields(self, bending_frequency_scales=tuple(float(x) for x in scales))
        t = self.times
        if isinstance(t, str):
            if t != "auto":
                c.fail("times", t, "must be 'auto' or a list of times (s)")
            t = None
        elif t is not None:
            t = c.array("times", t, increasing=True, bound="time")
        set_fields(self, times=t,
                   initial_points=c.integer("initial_points", self.initial_points, minimum=2,
                                            maximum=50),
                   max_points=c.integer("max_points", self.max_points, minimum=1, maximum=200),
                   starts=c.integer("starts", self.starts, minimum=1, maximum=20),
                   max_iter=c.integer("max_iter", self.max_iter, minimum=1, maximum=5000),
                   time_limit=c.number("time_limit", self.time_limit, positive=True),
                   omega_n=c.number("omega_n", self.omega_n, positive=True, bound="frequency"),
                   bandwidth=c.number("bandwidth", self.bandwidth, positive=True,
                                      bound="frequency"),
                   verify_step=c.number("verify_step", self.verify_step, bound="time"))
        if self.verify_step < 0:
            c.fail("verify_step", self.verify_step, "must be >= 0 s (0: the trajectory times)")
        _below(self, c, design_margin_db=6.0, design_margin_deg=20.0)


@dataclass(frozen=True, eq=False)
class TuneRequirements(ArrayEq):
    """A validated requirements file (module docstring)."""

    name: str
    source: str
    margins: MarginGoals
    hardware: Servo
    crossover: tuple[float, float] | None = None
    gain_bands: tuple[GainBand, ...] = ()
    structure: TuneStructure = field(default_factory=TuneStructure)
    design: DesignOptions = field(default_factory=DesignOptions)
    dispersions: DispersionOptions | None = None
    provenance: FrozenDict = field(default_factory=FrozenDict, compare=False)

    def __post_init__(self):
        c = Check(self.source if isinstance(self.source, str) else "TuneRequirements")
        if self.dispersions is not None:
            c.instance("dispersions", self.dispersions, DispersionOptions)
        c.string("name", self.name)
        c.instance("margins", self.margins, MarginGoals)
        if not self.margins.phase_margin_deg < TUNE_MAX_PHASE_MARGIN_DEG:
            c.fail("margins.phase_margin_deg", self.margins.phase_margin_deg,
                   f"must be below {TUNE_MAX_PHASE_MARGIN_DEG:g} (tune designs the Nichols "
                   "exclusion region with it)")
        c.instance("hardware", self.hardware, Servo)
        c.instance("structure", self.structure, TuneStructure)
        c.instance("design", self.design, DesignOptions)
        set_fields(self, gain_bands=c.instances("gain_bands", self.gain_bands, GainBand),
                   provenance=freeze(self.provenance))
        if self.crossover is not None:
            lo, hi = self.crossover
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
                c.fail("crossover", self.crossover, "needs 0 < omega_min < omega_max")

    @property
    def actuator(self) -> tuple[float | None, float | None]:
        """Deprecated: ``(omega, damping_ratio)`` of the servo (use ``hardware``, a
        :class:`~gnc_slosh.description.Servo`)."""
        warnings.warn("TuneRequirements.actuator is deprecated: use TuneRequirements.hardware "
                      "(a Servo)", DeprecationWarning, stacklevel=2)
        return self.hardware.dynamics

    def controller_requirements(self) -> dict:
        """The ``[requirements]`` table of a controller file checked by ``gnc-slosh margins``.

        Returns
        -------
        dict
            ``gain_margin_db`` when the upper and lower goals are equal, else
            ``gain_margin_upper_db`` and ``gain_margin_lower_db`` (both checked); and
            ``phase_margin_deg``, ``delay_margin``, ``disk_margin``.
        """
        m = self.margins
        gm = ({"gain_margin_db": m.gain_margin_upper_db} if m.is_symmetric else
              {"gain_margin_upper_db": m.gain_margin_upper_db,
               "gain_margin_lower_db": m.gain_margin_lower_db})
        return {**gm, "phase_margin_deg": m.phase_margin_deg, "delay_margin": m.delay_margin,
                "disk_margin": m.disk_margin}


def crossover_table(tab: Table) -> tuple[float, float]:
    """The ``[crossover]`` table (``omega_min`` < ``omega_max``, rad/s) of a requirements or
    controller file.

    Parameters
    ----------
    tab : Table
        The table (its file and path name the errors).

    Returns
    -------
    tuple of float
        ``(omega_min, omega_max)``, rad/s.
    """
    tab.check_keys(keys("requirements.crossover"))
    lo = tab.number("omega_min", tab.get("omega_min"), positive=True, bound="frequency")
    hi = tab.number("omega_max", tab.get("omega_max"), positive=True, bound="frequency")
    if not hi > lo:
        tab.fail("omega_max", hi, f"must be above omega_min = {lo:g} rad/s")
    return lo, hi


def _referenced_file(tab: Table, key: str, source: str, kind: str) -> Path:
    """The file named by ``tab[key]``: a path relative to the requirements file's folder,
    else (a plain name) a bundled file of ``kind``."""
    name = tab.string(key, tab.get(key))
    here = Path(source).parent / name
    if here.is_file():
        return here
    if Path(name).name == name:
        try:
            return bundled_path(name, kind)
        except InputError as exc:
            tab.fail(key, name, f"is neither a file next to {Path(source).name} nor a "
                     f"bundled {kind} file ({exc.reason})")
    tab.fail(key, name, f"no such file (relative to {Path(source).parent})")


def _dispersions(tab: Table, source: str) -> DispersionOptions:
    """The ``[dispersions]`` table; its file is a path relative to the requirements file's
    folder, else (a plain name) a bundled dispersion file."""
    tab.check_keys(keys("requirements.dispersions"))
    path = _referenced_file(tab, "file", source, "dispersions")
    opts = {k: tab.get(k) for k in ("design_samples", "rounds") if tab.has(k)}
    return tab.build(DispersionOptions, None, path=path, **opts)


def requirements_from_dict(data: dict, source: str = "<requirements>") -> TuneRequirements:
    """Build :class:`TuneRequirements` from parsed TOML data.

    Parameters
    ----------
    data : dict
        Parsed TOML.
    source : str
        Name of the data in error messages.

    Returns
    -------
    TuneRequirements
    """
    top = Table(source, "", data)
    top.check_keys(keys("requirements"))

    def part(name, cls):
        if not top.has(name):
            return cls()
        return top.table(name).make(cls, keys(f"requirements.{name}"))

    margins = part("margins", MarginGoals)
    hardware = _hardware(top.table("hardware"))
    structure = part("structure", TuneStructure)
    design = part("design", DesignOptions)
    if design.start is not None:   # (a controller file next to this one, or a bundled one)
        design = dataclasses.replace(design, start=_referenced_file(
            top.table("design"), "start", source, "controller"))
    bands = tuple(t.make(GainBand, keys("requirements.gain_stabilisation"))
                  for t in top.tables("gain_stabilisation"))
    cross = crossover_table(top.table("crossover")) if top.has("crossover") else None
    disp = _dispersions(top.table("dispersions"), source) if top.has("dispersions") else None
    prov = top.get("provenance", {})
    if not isinstance(prov, dict):
        top.fail("provenance", prov, "must be a table")
    name = top.string("name", top.get("name", Path(source).stem))
    return top.build(TuneRequirements, None, name=name, source=source, margins=margins,
                     hardware=hardware, crossover=cross, gain_bands=bands,
                     structure=structure, design=design, dispersions=disp, provenance=prov)


def load_requirements(path: str | Path) -> TuneRequirements:
    """Read and validate a tuning requirements TOML file.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    TuneRequirements

    Raises
    ------
    InputError
        Unreadable file, TOML syntax error, unknown key (naming the closest valid key), a
        value outside its rule (the message names the file, the field and the value).

    Examples
    --------
    >>> from gnc_slosh.description.bundled import bundled_path
    >>> r = load_requirements(bundled_path("expendable_requirements"))
    >>> r.margins.phase_margin_deg, r.gain_bands[0].max_gain_db < 0
    (30.0, True)
    """
    data, src = read_toml(path, "requirements file")
    return requirements_from_dict(data, src)
