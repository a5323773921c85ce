"""The accepted keys of every input file, with type, unit, default and rule, as data.

This table is the one place that says which keys a vehicle file, a controller file and a
trajectory CSV accept: the readers (:func:`~gnc_slosh.description.load_vehicle`,
:func:`~gnc_slosh.description.load_controller`,
:func:`~gnc_slosh.description.load_trajectory`) reject any key not listed here, and the
file-format reference of the documentation is generated from it (:func:`format_reference`),
so the two cannot drift apart.  The value rules themselves are enforced by the description
classes (:mod:`gnc_slosh.description._fields`); the ``rule`` text here states them for the
reader, and a test checks both agree on the key sets.

Examples
--------
>>> from gnc_slosh.description.schema import keys
>>> keys("vehicle.engine")
('gimbal_station', 'max_deflection')
"""

from __future__ import annotations

from dataclasses import dataclass

from ..conventions import STANDARD_GRAVITY

__all__ = ["Key", "Section", "SCHEMA", "keys", "section", "FILTER_KINDS", "TRAJECTORY_UNITS",
           "TRAJECTORY_REQUIRED", "DISPERSION_TARGETS", "OUTPUT_UNITS", "OUTPUT_COLUMN",
           "output_column", "format_reference"]

REQUIRED = "required"


@dataclass(frozen=True)
class Key:
    """One accepted key: its ``name``, value ``type``, ``unit`` (SI; ``-`` for none),
    ``default`` (``"required"`` when it must be given), the ``rule`` on its value and a
    one-line ``doc``."""

    name: str
    type: str
    unit: str
    default: str
    rule: str
    doc: str


@dataclass(frozen=True)
class Section:
    """The keys of one table (TOML) or the columns of one file (CSV)."""

    file: str
    title: str
    doc: str
    keys: tuple[Key, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """The key (or column) names of the section, in file order."""
        return tuple(k.name for k in self.keys)


_N, _S, _I, _L = "number", "string", "integer", "number or list of numbers"
_T, _A, _LS = "table", "array of tables", "list of strings"

#: Filter kinds of a controller file and the value keys each takes.
FILTER_KINDS = {"lowpass": ("omega", "damping_ratio"),
                "notch": ("omega", "zeta_zero", "zeta_pole"),
                "section": ("omega_zero", "zeta_zero", "omega_pole", "zeta_pole")}

#: Trajectory columns and the units accepted for each (factor to SI).
TRAJECTORY_UNITS = {
    "time": {"s": 1.0},
    "thrust": {"N": 1.0, "kN": 1e3, "MN": 1e6},
    "drag": {"N": 1.0, "kN": 1e3, "MN": 1e6},
    "axial_accel": {"m/s^2": 1.0, "m/s2": 1.0, "g": STANDARD_GRAVITY},
    "propellant_mass": {"kg": 1.0, "t": 1e3},
    "mass_flow": {"kg/s": 1.0},
    "dynamic_pressure": {"Pa": 1.0, "kPa": 1e3},
    "mach": {"-": 1.0, "1": 1.0},
    "airspeed": {"m/s": 1.0},
    "altitude": {"m": 1.0, "km": 1e3},
}
#: Dispersion targets: name -> (kind, unit of the sampled value, what it perturbs).  ``scale``
#: multiplies the nominal value (nominal sample 1), ``offset`` adds to it (nominal 0), ``value``
#: replaces it.  ``<tank>`` is a tank name or ``*`` (every tank, one common factor), ``<mode>``
#: a bending-mode name or ``*``.
DISPERSION_TARGETS = {
    "structure.mass": ("scale", "-", "dry mass, added at the dry CG"),
    "structure.station_cg": ("offset", "m", "dry CG station"),
    "structure.inertia": ("scale", "-", "dry pitch inertia about the dry CG"),
    "tanks.<tank>.slosh_frequency": ("scale", "-", "every slosh mode of the tank: L -> L/s^2 "
                                     "at fixed Gamma and mass station, omega -> s omega"),
    "tanks.<tank>.slosh_mass": ("scale", "-", "pendulum masses (the difference joins the "
                                "fixed liquid; liquid mass and static CG kept)"),
    "tanks.<tank>.hinge_offset": ("offset", "m", "hinge and mass moved together"),
    "tanks.<tank>.damping_ratio": ("value", "-", "slosh damping ratio, every mode and time"),
    "aero.cn_alpha": ("scale", "-", "normal-force slope N_alpha = q S C_N_alpha"),
    "aero.cp_station": ("offset", "m", "centre-of-pressure station"),
    "fins.cn_delta": ("scale", "-", "fin normal-force slope"),
    "engine.thrust": ("scale", "-", "thrust (Gamma and the slosh frequencies follow)"),
    "actuator.omega": ("scale", "-", "TVC servo natural frequency"),
    "actuator.damping_ratio": ("value", "-", "TVC servo damping ratio"),
    "controller.delay": ("value", "s", "pure loop delay"),
    "bending.<mode>.omega": ("scale", "-", "bending frequency"),
    "bending.<mode>.damping_ratio": ("scale", "-", "bending structural damping ratio"),
    "bending.<mode>.phi_tvc": ("scale", "-", "mode displacement at the gimbal"),
    "bending.<mode>.sigma_tvc": ("scale", "-", "mode slope at the gimbal"),
    "bending.<mode>.phi_imu": ("scale", "-", "mode displacement at the IMU"),
    "bending.<mode>.sigma_imu": ("scale", "-", "mode slope at the IMU"),
    "imu.station": ("offset", "m", "IMU station"),
    "wind.<field>": ("value", "SI", "a numeric field of the scenario's [wind] by its path, "
                     "e.g. wind.steady, wind.gusts.0.amplitude (Monte Carlo flights only; an "
                     "integer field takes the value rounded)"),
}

#: Columns every trajectory must have.
TRAJECTORY_REQUIRED = ("time", "thrust", "dynamic_pressure", "mach", "airspeed", "altitude")


#: The bounds of the servo description (:class:`gnc_slosh.description.servo.Servo`), the same
#: in a controller file and a requirements file.
_OMEGA_RULE, _ZETA_RULE, _DELAY_RULE = "> 0, <= 1e6", "> 0, <= 1e3", ">= 0, <= 1"


def _k(name, type_, unit, default, rule, doc):
    return Key(name, type_, unit, default, rule, doc)


_SECTIONS = [
    Section("vehicle", "top level", "The vehicle file (TOML); stations in m from the "
            "vehicle's datum, positive forward.", (
        _k("name", _S, "-", REQUIRED, "", "Vehicle name shown in reports."),
        _k("default_trajectory", _S, "-", REQUIRED, "a CSV file",
           "Trajectory file, relative to the vehicle file's folder."),
        _k("length", _N, "m", "none", "> 0", "The vehicle spans stations [0, length]."),
        _k("min_fill_ratio", _N, "-", "0.02", "> 0",
           "A tank filled below min_fill_ratio x radius freezes its slosh modes into the "
           "rigid mass (a ratio above 1 freezes them on purpose)."),
        _k("provenance", _T, "-", REQUIRED, "", "Where the numbers come from."),
        _k("structure", _T, "-", REQUIRED, "", "Dry structure."),
        _k("tanks", _A, "-", "none", "unique names", "Propellant tanks, [[tanks]]."),
        _k("engine", _T, "-", REQUIRED, "", "Gimballed engine."),
        _k("fins", _T, "-", "none", "needs [aero]", "Aerodynamic control fins."),
        _k("aero", _T, "-", "none", "", "Body aerodynamics."),
        _k("imu", _T, "-", REQUIRED, "", "Inertial measurement unit."),
        _k("bending", _A, "-", "none", "", "Bending modes, [[bending]]."),
    )),
    Section("vehicle.provenance", "[provenance]", "Where the vehicle's numbers come from.", (
        _k("source", _S, "-", REQUIRED, "", "The source of the numbers."),
        _k("estimates", _LS, "-", "[]", "", "Which values are estimates."),
        _k("references", _LS, "-", "[]", "", "References."),
        _k("datum", _S, "-", "none", "", "The station datum, e.g. 'nozzle exit plane, "
           "positive forward'."),
        _k("notes", _S, "-", "none", "", "Free notes."),
    )),
    Section("vehicle.structure", "[structure]", "Dry structure: everything but the "
            "propellant.", (
        _k("mass", _N, "kg", REQUIRED, "> 0", "Dry mass."),
        _k("station_cg", _N, "m", REQUIRED, "finite", "Station of the dry CG."),
        _k("inertia", _N, "kg m^2", REQUIRED, "> 0", "Pitch inertia about the dry CG."),
    )),
    Section("vehicle.tanks", "[[tanks]]", "One propellant tank; ``bottom_station`` is the "
            "station of its lowest (aft) point.", (
        _k("name", _S, "-", REQUIRED, "a letter, then letters, digits, _",
           "Tank name (names CSV columns and model signals)."),
        _k("propellant", _S, "-", REQUIRED, "", "Propellant (sets the default viscosity: "
           "LOX, LH2, RP-1, LCH4, MMH, N2O4, water)."),
        _k("density", _N, "kg/m^3", REQUIRED, "> 0", "Liquid density."),
        _k("radius", _N, "m", REQUIRED, "> 0", "Inner radius (equatorial for spheroids)."),
        _k("barrel_length", _N, "m", "required for cylinders, else 0",
           "> 0 (cylinders); 0 (sphere, spheroid)", "Length of the cylindrical barrel."),
        _k("bottom_station", _N, "m", REQUIRED, "finite", "Station of the tank's lowest point."),
        _k("initial_propellant", _N, "kg", REQUIRED, ">= 0, <= capacity",
           "Propellant at lift-off."),
        _k("n_modes", _I, "-", "2", ">= 1", "Slosh modes modelled."),
        _k("damping_ratio", _N, "-", "smooth-wall estimate", ">= 0; required for "
           "non-cylinder shapes", "Slosh damping ratio override."),
        _k("kinematic_viscosity", _N, "m^2/s", "by propellant", "> 0",
           "For the smooth-wall damping estimate."),
        _k("shape", _S, "-", "cylinder", "cylinder, domed_cylinder, sphere, spheroid",
           "Tank shape (non-flat shapes use the finite-element slosh solver)."),
        _k("dome_ratio_bottom", _N, "-", "0", ">= 0; domed_cylinder only",
           "Bottom dome depth / radius."),
        _k("dome_ratio_top", _N, "-", "0", ">= 0; domed_cylinder only",
           "Top dome depth / radius."),
        _k("half_height", _N, "m", "none", "> 0; required for (and only for) spheroid",
           "Polar half height of a spheroid."),
        _k("slosh_rtol", _N, "-", "1e-5", "> 0", "Slosh solver tolerance (non-flat tanks)."),
        _k("table_nodes", _I, "-", "13", ">= 3",
           "Fill levels tabulated for non-flat tanks."),
    )),
    Section("vehicle.engine", "[engine]", "The gimballed engine.", (
        _k("gimbal_station", _N, "m", REQUIRED, "finite", "Station of the gimbal."),
        _k("max_deflection", _N, "rad", REQUIRED, "in (0, pi/2)", "Deflection limit."),
    )),
    Section("vehicle.fins", "[fins]", "Aerodynamic control fins (need ``[aero]``); tables "
            "are interpolated linearly in Mach and held beyond their ends.", (
        _k("station", _N, "m", REQUIRED, "finite", "Station of the fin normal force."),
        _k("mach", _L, "-", REQUIRED, ">= 0, increasing", "Mach breakpoints."),
        _k("cn_delta", _L, "1/rad", REQUIRED, "1 or len(mach) entries",
           "Fin normal-force slope on aero.reference_area."),
    )),
    Section("vehicle.aero", "[aero]", "Body aerodynamics, tabulated against Mach.", (
        _k("reference_area", _N, "m^2", REQUIRED, "> 0", "Reference area."),
        _k("mach", _L, "-", REQUIRED, ">= 0, increasing", "Mach breakpoints."),
        _k("cn_alpha", _L, "1/rad", REQUIRED, "1 or len(mach) entries",
           "Normal-force slope."),
        _k("cp_station", _L, "m", REQUIRED, "1 or len(mach) entries",
           "Centre-of-pressure station."),
    )),
    Section("vehicle.imu", "[imu]", "The inertial measurement unit.", (
        _k("station", _N, "m", REQUIRED, "finite", "Station of the IMU."),
    )),
    Section("vehicle.bending", "[[bending]]", "One bending mode tabulated against flight time "
            "(every column has one entry per time, or one: a constant).", (
        _k("name", _S, "-", "''", "", "Mode name."),
        _k("time", _L, "s", REQUIRED, "increasing", "Time breakpoints."),
        _k("omega", _L, "rad/s", REQUIRED, "> 0", "Natural frequency."),
        _k("damping_ratio", _L, "-", REQUIRED, ">= 0", "Structural damping ratio."),
        _k("generalized_mass", _L, "kg", REQUIRED, "> 0", "Generalised mass."),
        _k("phi_tvc", _L, "-", REQUIRED, "finite", "Mode displacement at the gimbal."),
        _k("sigma_tvc", _L, "1/m", REQUIRED, "finite", "Mode slope at the gimbal."),
        _k("phi_imu", _L, "-", REQUIRED, "finite", "Mode displacement at the IMU."),
        _k("sigma_imu", _L, "1/m", REQUIRED, "finite", "Mode slope at the IMU."),
    )),
    Section("controller", "top level", "The controller file (TOML): "
            "delta_tvc_cmd = -(K_theta theta + K_rate theta_dot + K_drift z + K_drift_rate "
            "z_dot), filtered, through the actuator and the delay.", (
        _k("name", _S, "-", "file name", "", "Controller name."),
        _k("delay", _N, "s", "0", _DELAY_RULE, "Pure delay in the loop (with [actuator]: the "
           "servo description, as a requirements file's [hardware])."),
        _k("imu_station", _N, "m", "none", "must match the vehicle's",
           "Station of the IMU the design assumed."),
        _k("provenance", _T, "-", "{}", "free-form table", "Source, notes, references."),
        _k("gains", _T, "-", REQUIRED, "", "Scheduled gains."),
        _k("filters", _A, "-", "none", "", "Second-order sections in series, [[filters]]."),
        _k("actuator", _T, "-", "none (ideal)", "", "TVC servo."),
        _k("requirements", _T, "-", "6 dB / 30 deg", "", "Margin requirements."),
        _k("gain_stabilisation", _A, "-", "none", "", "Loop-shape limits checked by "
           "gnc-slosh margins: |L| <= max_gain_db over [omega_min, omega_max], "
           "[[gain_stabilisation]] (the keys of the requirements file's)."),
        _k("crossover", _T, "-", "none", "", "Gain-crossover range checked by gnc-slosh "
           "margins: every gain crossover within [omega_min, omega_max], [crossover] (the "
           "keys of the requirements file's)."),
    )),
    Section("controller.gains", "[gains]", "Gains interpolated linearly in time; the schedule "
            "must cover the analysed times (never extrapolated).", (
        _k("time", _L, "s", REQUIRED, "increasing", "Breakpoints."),
        _k("attitude", _L, "rad/rad", REQUIRED, "1 or len(time) entries", "K_theta."),
        _k("rate", _L, "s", REQUIRED, "1 or len(time) entries", "K_rate."),
        _k("drift", _L, "rad/m", "0", "1 or len(time) entries", "K_drift."),
        _k("drift_rate", _L, "rad s/m", "0", "1 or len(time) entries", "K_drift_rate."),
    )),
    Section("controller.filters", "[[filters]]", "A second-order section with unit DC gain; "
            "its ``kind`` decides which value keys it takes (lowpass: omega, damping_ratio; "
            "notch: omega, zeta_zero, zeta_pole; section: omega_zero, zeta_zero, omega_pole, "
            "zeta_pole).  Values may be lists scheduled on ``time``.", (
        _k("kind", _S, "-", REQUIRED, "lowpass, notch, section", "Section kind."),
        _k("name", _S, "-", "none", "", "Label."),
        _k("time", _L, "s", "none (constant)", "increasing", "Schedule breakpoints."),
        _k("omega", _L, "rad/s", "required (lowpass, notch)", "> 0",
           "Pole (and notch) frequency."),
        _k("damping_ratio", _L, "-", "required (lowpass)", "> 0", "Pole damping."),
        _k("omega_zero", _L, "rad/s", "required (section)", "> 0", "Numerator frequency."),
        _k("zeta_zero", _L, "-", "required (notch, section)", ">= 0", "Numerator damping."),
        _k("omega_pole", _L, "rad/s", "required (section)", "> 0", "Pole frequency."),
        _k("zeta_pole", _L, "-", "required (notch, section)", "> 0", "Pole damping."),
    )),
    Section("controller.actuator", "[actuator]", "The TVC servo.", (
        _k("omega", _N, "rad/s", REQUIRED, _OMEGA_RULE, "Natural frequency (bandwidth if "
           "first order)."),
        _k("damping_ratio", _N, "-", "required if order = 2", _ZETA_RULE + "; not with order = 1",
           "Damping ratio."),
        _k("order", _I, "-", "2", "1 or 2", "Servo order."),
    )),
    Section("controller.requirements", "[requirements]", "Margin requirements (EUCASS 2023 "
            "Fig. 7 defaults).", (
        _k("gain_margin_db", _N, "dB", "6", ">= 0, < 40", "Upper and lower gain margin (sugar: "
           "both margins equal; not with them)."),
        _k("gain_margin_upper_db", _N, "dB", "gain_margin_db", ">= 0, < 40", "Upper gain margin."),
        _k("gain_margin_lower_db", _N, "dB", "gain_margin_db", ">= 0, < 40", "Lower gain margin "
           "(its magnitude: GM- <= -value)."),
        _k("phase_margin_deg", _N, "deg", "30", ">= 0, < 180", "Phase margin."),
        _k("delay_margin", _N, "s", "0", ">= 0, <= 1", "Delay margin."),
        _k("disk_margin", _N, "-", "0", ">= 0, < 2", "Disk margin alpha."),
    )),
    Section("requirements", "top level", "The tuning requirements file (TOML) read by "
            "``gnc-slosh tune``: what the loop broken at ``delta_tvc`` must achieve at every "
            "trajectory time, the controller structure and the design options.", (
        _k("name", _S, "-", "file name", "", "Requirements name (shown in the report)."),
        _k("provenance", _T, "-", "{}", "free-form table", "Source, notes, references."),
        _k("margins", _T, "-", "6 dB / 30 deg", "", "Margin goals."),
        _k("crossover", _T, "-", "none", "", "Gain-crossover frequency range."),
        _k("gain_stabilisation", _A, "-", "none", "", "Bands where |L| must stay below a "
           "level, [[gain_stabilisation]]."),
        _k("structure", _T, "-", "2 sections", "", "Controller structure."),
        _k("hardware", _T, "-", REQUIRED, "", "Servo and loop delay of the design."),
        _k("design", _T, "-", "auto", "", "Design points and optimiser options."),
        _k("dispersions", _T, "-", "none", "", "Dispersed vehicles joining the design and "
           "the verification."),
    )),
    Section("requirements.margins", "[margins]", "Margin goals at the plant input "
            "(EUCASS 2023 Fig. 7 defaults: the Nichols exclusion region 6 dB / 30 deg, a hard "
            "constraint of the synthesis).", (
        _k("gain_margin_upper_db", _N, "dB", "6", ">= 0, < 40", "Upper gain margin."),
        _k("gain_margin_lower_db", _N, "dB", "6", ">= 0, < 40",
           "Lower gain margin (its magnitude: GM- <= -value)."),
        _k("phase_margin_deg", _N, "deg", "30", ">= 0, < 90 (tune designs the Nichols region "
           "with it; a controller file takes < 180)", "Phase margin."),
        _k("delay_margin", _N, "s", "0", ">= 0, <= 1", "Delay margin (designed for: the lag "
           "side of the Nichols region widens to omega delay_margin, up to 170 deg)."),
        _k("disk_margin", _N, "-", "0", ">= 0, < 2", "Symmetric disk margin alpha (0: none; "
           "also the target of the H-infinity objective, at least 2/3)."),
    )),
    Section("requirements.crossover", "[crossover]", "Every gain crossover of the loop "
            "within [omega_min, omega_max].", (
        _k("omega_min", _N, "rad/s", REQUIRED, "> 0", "Lowest crossover."),
        _k("omega_max", _N, "rad/s", REQUIRED, "> omega_min", "Highest crossover."),
    )),
    Section("requirements.gain_stabilisation", "[[gain_stabilisation]]", "Gain "
            "stabilisation of a (bending) mode: the loop gain at most max_gain_db over the band.", (
        _k("name", _S, "-", "''", "", "Label (e.g. the mode)."),
        _k("omega_min", _N, "rad/s", REQUIRED, "> 0", "Band start."),
        _k("omega_max", _N, "rad/s", REQUIRED, "> omega_min", "Band end."),
        _k("max_gain_db", _N, "dB", REQUIRED, "< 0", "Largest loop gain in the band."),
    )),
    Section("requirements.structure", "[structure]", "Controller structure: delta_tvc_cmd = "
            "-F_1(s)...F_n(s) (K_theta theta_imu + K_rate theta_dot_imu), F_i unit-DC-gain "
            "second-order sections (roll-off, lead/lag or notch), scheduled in time.", (
        _k("sections", _I, "-", "2", "0 to 3", "Number of second-order sections."),
        _k("omega_max", _N, "rad/s", "400", "> 0, <= 1e6", "Largest section frequency."),
        _k("zeta_max", _N, "-", "20", "> 0", "Largest section damping ratio."),
        _k("zeta_min", _N, "-", "1e-4", "> 0, <= 1, < zeta_max", "Smallest section damping "
           "ratio (zeros and poles): a floor on the notch damping, so that a notch stays "
           "broad enough for the frequency uncertainty of the mode it attenuates."),
    )),
    Section("requirements.hardware", "[hardware]", "The servo and delay the controller is "
            "designed with (written to the controller file).", (
        _k("actuator_omega", _N, "rad/s", REQUIRED, _OMEGA_RULE, "Servo natural frequency "
           "(a controller file's actuator.omega)."),
        _k("actuator_damping_ratio", _N, "-", "none (first order)", _ZETA_RULE,
           "Servo damping ratio (actuator.damping_ratio)."),
        _k("delay", _N, "s", "0", _DELAY_RULE, "Loop delay (a controller file's delay)."),
    )),
    Section("requirements.design", "[design]", "Design points and options.", (
        _k("times", "'auto' or list of numbers", "s", "auto",
           "'auto' or an increasing list of times", "Design times; 'auto' adds the worst time "
           "of each run of failing times (up to 4 per verification)."),
        _k("initial_points", _I, "-", "3", "2 to 50", "Evenly spaced start points (auto)."),
        _k("max_points", _I, "-", "20", ">= 1, <= 200", "Most design points (auto)."),
        _k("time_limit", _N, "s", "1800", "> 0", "Wall-clock limit of the run."),
        _k("starts", _I, "-", "2", "1 to 20", "Optimiser starts per design point."),
        _k("max_iter", _I, "-", "200", "1 to 5000", "BFGS iterations per start."),
        _k("design_margin_db", _N, "dB", "0.5", ">= 0, < 6",
           "Design tightening of the gain margins and gain bands."),
        _k("design_margin_deg", _N, "deg", "2", ">= 0, < 20",
           "Design tightening of the phase margin."),
        _k("omega_n", _N, "rad/s", "2", "> 0", "Natural frequency of the start PD."),
        _k("bandwidth", _N, "rad/s", "8", "> 0", "Complementary-sensitivity weight corner."),
        _k("verify_step", _N, "s", "0", ">= 0", "Also verify between the trajectory times, "
           "every verify_step s (the gains are interpolated in time; 0: trajectory times "
           "only)."),
        _k("bending_frequency_scales", "list of numbers", "-", "[] (nominal only)",
           "each in [0.5, 2]; at most 4", "Robust design over the bending frequency: at each "
           "design point the design models of the vehicle with every bending frequency times "
           "each scale join the hard loop constraints, and the scaled vehicles are verified "
           "too (the worst case over the bending frequency is reported)."),
        _k("bending_corner", _T, "-", "{} (none)", "keys: damping_ratio, generalized_mass, "
           "phi_tvc, sigma_tvc, phi_imu, sigma_imu; scales in [0.1, 10]", "Other bending "
           "fields scaled on every vehicle of bending_frequency_scales (a dispersion box's "
           "corner: e.g. {damping_ratio = 0.5, phi_tvc = 1.2, sigma_imu = 1.2}); with it a "
           "scale of 1 is allowed."),
        _k("corners", "array of tables", "-", "[] (none)", "at most 4; each: scale (the "
           "bending-frequency scale, in [0.5, 2], required) and any of damping_ratio, "
           "generalized_mass, phi_tvc, sigma_tvc, phi_imu, sigma_imu (scales in [0.1, 10])",
           "Corners of a dispersion box as robust design vehicles held to the margins only "
           "(the bending mode may be phase-stabilised there): e.g. [{scale = 1.15, "
           "damping_ratio = 0.5, phi_tvc = 1.2, sigma_imu = 1.2}]; verified on the grid with "
           "the scaled vehicles."),
        _k("robust_bands", "boolean", "-", "true", "true or false", "Whether the vehicles of "
           "bending_frequency_scales must meet the [[gain_stabilisation]] bands and the "
           "[crossover] range too (true), or the margins only (false: the scaled bending mode "
           "may be phase-stabilised, as the margin verdicts of gnc-slosh dispersions allow)."),
        _k("start", "string", "-", "none", "a controller file: a path relative to this file's "
           "folder, or a bundled controller name; its gains and sections = [structure] "
           "sections, covering the trajectory", "Warm start of every design point: the "
           "controller's schedule evaluated at the design time (a retune from an earlier "
           "design stays in its design family)."),
    )),
    Section("requirements.dispersions", "[dispersions]", "Dispersed vehicles in the same run: "
            "once the nominal loop is verified at every time, the samples of a dispersion file "
            "are verified too (the margin goals at every time; the file's [verification] "
            "probability and confidence decide), and the worst failing samples join the design "
            "set at their worst times.", (
        _k("file", _S, "-", REQUIRED, "", "Dispersion file: a path (relative to this file) or "
           "a bundled name."),
        _k("design_samples", _I, "-", "2", "0 to 20",
           "Worst failing samples added to the design set per round."),
        _k("rounds", _I, "-", "2", "0 to 10", "Design rounds with dispersed samples."),
    )),
    Section("trajectory", "columns", "The trajectory CSV: lines starting with ``#`` are "
            "provenance comments; the first other line is the header, each column "
            "``name [unit]``; values are converted to SI on reading.  Exactly one of drag / "
            "axial_accel; each tank needs its propellant_mass or its mass_flow column.", (
        _k("time", _N, "s", REQUIRED, "increasing", "Flight time."),
        _k("thrust", _N, "N, kN, MN", REQUIRED, ">= 0", "Gimballed thrust."),
        _k("drag", _N, "N, kN, MN", "or axial_accel", ">= 0", "Axial aerodynamic force."),
        _k("axial_accel", _N, "m/s^2, m/s2, g", "or drag", "", "Sensed axial acceleration."),
        _k("propellant_mass:<tank>", _N, "kg, t", "or mass_flow:<tank>", ">= 0",
           "Propellant in a tank."),
        _k("mass_flow:<tank>", _N, "kg/s", "or propellant_mass:<tank>", ">= 0",
           "Outflow from a tank."),
        _k("dynamic_pressure", _N, "Pa, kPa", REQUIRED, ">= 0", "Dynamic pressure q_bar."),
        _k("mach", _N, "-, 1", REQUIRED, ">= 0", "Mach number."),
        _k("airspeed", _N, "m/s", REQUIRED, ">= 0", "Airspeed."),
        _k("altitude", _N, "m, km", REQUIRED, "", "Altitude."),
    )),
    Section("dispersions", "top level", "The dispersion file (TOML) of ``gnc-slosh "
            "dispersions``: which vehicle and controller parameters are uncertain, and how.  "
            "One sample is one vehicle for the whole flight (parameters constant along the "
            "trajectory).", (
        _k("name", _S, "-", REQUIRED, "", "Name shown in reports."),
        _k("provenance", _T, "-", REQUIRED, "", "Where the ranges come from."),
        _k("sampling", _T, "-", "see [sampling]", "", "Sampling design."),
        _k("verification", _T, "-", "see [verification]", "", "Probabilistic verdicts."),
        _k("parameters", _A, "-", REQUIRED, "at least one; each target once",
           "Dispersed parameters, [[parameters]]."),
    )),
    Section("dispersions.provenance", "[provenance]", "Where the dispersion ranges come from "
            "(further keys are kept as free text).", (
        _k("source", _S, "-", REQUIRED, "", "The source of the ranges."),
        _k("references", _LS, "-", "[]", "", "References."),
    )),
    Section("dispersions.sampling", "[sampling]", "The sampling design (``scipy.stats.qmc``); "
            "sample i has the same values whatever the workers or chunk size.", (
        _k("method", _S, "-", "lhs", "lhs, sobol, random",
           "Latin hypercube, scrambled Sobol or plain Monte Carlo."),
        _k("samples", _I, "-", "200", ">= 1", "N (the command line's --samples overrides)."),
        _k("seed", _I, "-", "1", ">= 0", "Seed (--seed overrides)."),
    )),
    Section("dispersions.verification", "[verification]", "The verdict \"requirement met "
            "with probability >= p at confidence c\" (order statistics, Clopper-Pearson "
            "bound).", (
        _k("probability", _N, "-", "0.95", "in (0, 1)", "p."),
        _k("confidence", _N, "-", "0.95", "in (0, 1)", "c."),
        _k("percentiles", _L, "%", "[1, 5, 50]", "in [0, 100]",
           "Margin percentiles reported per time."),
    )),
    Section("dispersions.parameters", "[[parameters]]", "One dispersed parameter: a target "
            "(table of targets below) and its distribution: uniform on [lo, hi], or normal "
            "truncated at mean +- truncate sigma.", (
        _k("target", _S, "-", REQUIRED, "a dispersion target",
           "What it perturbs, e.g. tanks.LOX.slosh_frequency; tanks.*.x = every tank."),
        _k("distribution", _S, "-", REQUIRED, "uniform, normal", "Distribution."),
        _k("lo", _N, "of the target", "required (uniform)", "<= hi; uniform only",
           "Lower bound."),
        _k("hi", _N, "of the target", "required (uniform)", ">= lo; uniform only",
           "Upper bound."),
        _k("mean", _N, "of the target", "1 (scale), 0 (offset); required (value)",
           "normal only", "Mean of the untruncated normal."),
        _k("sigma", _N, "of the target", "required (normal)", "> 0; normal only",
           "Standard deviation of the untruncated normal."),
        _k("truncate", _N, "-", "3", "> 0; normal only", "Truncation k (in sigma)."),
        _k("justification", _S, "-", REQUIRED, "not empty",
           "Where this range comes from (a source or 'engineering estimate: ...')."),
    )),
    Section("scenario", "top level", "The simulation scenario file (TOML) of ``gnc-slosh "
            "simulate``: time span, flight computer, actuator limits, sensors, initial "
            "states, wind and time-response limits.", (
        _k("name", _S, "-", "file name", "", "Scenario name (shown in the report)."),
        _k("provenance", _T, "-", "{}", "free-form table", "Source, notes, references."),
        _k("controller", _S, "-", "none (open loop)", "a controller file (relative to this "
           "file) or a bundled name", "The flight computer's control law; absent: TVC held "
           "at zero."),
        _k("time", _T, "-", REQUIRED, "", "Simulated time span."),
        _k("flight_computer", _T, "-", "100 Hz", "", "Frame rate of the discrete controller."),
        _k("actuator", _T, "-", "see [actuator]", "", "TVC limits."),
        _k("sensors", _T, "-", "no noise, no bias", "", "IMU noise and bias."),
        _k("initial", _T, "-", "all zero", "state names of the pitch-plane model",
           "Initial states (theta, theta_dot, z, z_dot, slosh_<mode>, slosh_<mode>_dot, "
           "bend_<mode>, bend_<mode>_dot, x_axial, x_axial_dot, actuator_delta, "
           "actuator_rate), SI."),
        _k("wind", _T, "-", "none", "", "Steady wind, altitude profile and gusts."),
        _k("requirements", _T, "-", "none", "", "Time-response limits (each checked when "
           "given)."),
        _k("integration", _T, "-", "automatic step", "", "Integrator options."),
        _k("indicators", _T, "-", "IMU station", "", "Flight indicator options."),
    )),
    Section("scenario.indicators", "[indicators]", "Flight indicators besides the peaks.", (
        _k("accel_station", _N, "m", "the vehicle's IMU station", "finite",
           "Station of the lateral acceleration (bending included at the IMU and gimbal "
           "stations, where the vehicle gives the mode shapes; rigid body elsewhere)."),
    )),
    Section("scenario.time", "[time]", "The simulated span; with ``freeze_at`` every "
            "parameter (mass properties, slosh, bending, aerodynamics, altitude, gains and "
            "filters) is held at that trajectory time.", (
        _k("start", _N, "s", "0", "inside the trajectory", "Start time."),
        _k("end", _N, "s", REQUIRED, "> start, inside the trajectory", "End time."),
        _k("freeze_at", _N, "s", "none", "inside the trajectory", "Frozen-time run."),
    )),
    Section("scenario.flight_computer", "[flight_computer]", "The controller runs once per "
            "frame (zero-order hold, its pure delay, filters by Tustin prewarped at notch "
            "frequencies).", (
        _k("rate_hz", _N, "Hz", "100", "> 0", "Frame rate."),
    )),
    Section("scenario.actuator", "[actuator]", "TVC servo limits (its dynamics come from the "
            "controller file).", (
        _k("max_rate", _N, "rad/s", "0.5", "> 0", "Gimbal rate limit (default: an "
           "engineering estimate, about 29 deg/s)."),
        _k("max_deflection", _N, "rad", "engine.max_deflection", "in (0, pi/2)",
           "Position limit."),
    )),
    Section("scenario.sensors", "[sensors]", "IMU errors: Gaussian noise per frame "
            "(standard deviation) from a seeded generator, and a constant bias.", (
        _k("theta_imu_noise", _N, "rad", "0", ">= 0", "Attitude noise."),
        _k("theta_dot_imu_noise", _N, "rad/s", "0", ">= 0", "Rate noise."),
        _k("theta_imu_bias", _N, "rad", "0", "finite", "Attitude bias."),
        _k("theta_dot_imu_bias", _N, "rad/s", "0", "finite", "Rate bias."),
        _k("seed", _I, "-", "0", ">= 0", "Noise seed (sample i uses [seed, i])."),
    )),
    Section("scenario.wind", "[wind]", "Wind against the trajectory's altitude (or time); "
            "the sum of the steady value, the profile and the gusts.  With "
            "``projection = 'normal'`` a value is the horizontal wind in the pitch plane, "
            "positive blowing downrange (tailwind), negative a headwind, and enters as "
            "v_wind = W sin(gamma) with gamma the flight-path angle (sin gamma = (dh/dt)/V); "
            "with 'lateral' it is v_wind itself (+z).", (
        _k("steady", _N, "m/s", "0", "finite", "Steady wind."),
        _k("profile", _S, "-", "none", "a CSV file (relative to this file)",
           "Columns 'altitude [m]', 'wind [m/s]'; linear in altitude, held beyond its ends."),
        _k("profiles", _LS, "-", "none", "CSV files (relative to this file); not with "
           "profile", "Several measured profiles, each as 'profile'; the flight uses the one "
           "at profile_choice."),
        _k("profile_choice", _I, "-", "0", "0 <= choice < len(profiles)",
           "Index of the flown profile (dispersible: a uniform on [-0.5, n - 0.5], rounded, "
           "gives the n profiles equal chances)."),
        _k("projection", _S, "-", "normal", "normal, lateral", "How values enter."),
        _k("gusts", _A, "-", "none", "", "1-cos gusts, [[wind.gusts]]."),
        _k("design_percentile", _N, "%", "none (no design profile)",
           "within the table's percentile columns", "Synthetic design profile: envelope "
           "percentile (linear between columns)."),
        _k("design_table", _S, "-", "illustrative_wind_envelope (bundled; NOT design data)",
           "a CSV file (relative to this file) or a bundled name", "Envelope table: "
           "'altitude [m]', then '<percentile> [m/s]' columns."),
        _k("design_peak_altitude", _N, "m", "required (design)", ">= 0",
           "Altitude where the profile reaches the envelope."),
        _k("design_shear", _N, "1/s", "required (design)", ">= 0",
           "Mean shear of the build-up over design_shear_interval below the peak."),
        _k("design_shear_interval", _N, "m", "1000", "> 0", "Reference interval."),
        _k("design_exponent", _N, "-", "0.7", "in (0, 1]",
           "Power of the build-up, Delta U ~ Delta h^k (Fichtl 1972)."),
        _k("design_back_off_shear", _N, "1/s", "design_shear", ">= 0",
           "Shear of the fall above the peak."),
        _k("design_direction", _S, "-", "tailwind", "tailwind, headwind",
           "Sign of the profile (+ blowing downrange)."),
        _k("design_gust_amplitude", _N, "m/s", "0", ">= 0", "Embedded 1-cos gust peak."),
        _k("design_gust_length", _N, "m", "300", "> 0", "Its whole length in altitude."),
        _k("design_gust_offset", _N, "m", "0", "finite",
           "Its centre above the peak altitude."),
        _k("turbulence", _S, "-", "none", "none, dryden, von_karman", "Turbulence model (the "
           "transverse component, added to v_wind normal to the path, not projected; "
           "von_karman: the MIL-HDBK-1797 rational fit)."),
        _k("turbulence_severity", _S, "-", "moderate", "light, moderate, severe",
           "MIL-F-8785C intensity vs altitude (Fig. 7 rows 3, 4, 6)."),
        _k("turbulence_intensity", _N, "m/s", "from the severity", ">= 0",
           "Constant intensity sigma."),
        _k("turbulence_scale", _N, "m", "MIL-F-8785C vs altitude (1750 ft Dryden, 2500 ft "
           "von Karman above 2000 ft)", "> 0",
           "Constant scale length L."),
        _k("turbulence_gain", _N, "-", "1", ">= 0", "Factor on the intensity."),
        _k("turbulence_seed", _I, "-", "0", ">= 0", "Seed (sample i uses [seed, i])."),
        _k("turbulence_step", _N, "s", "0.01", "> 0",
           "Sample interval of the generated turbulence (linear in between)."),
    )),
    Section("scenario.wind.gusts", "[[wind.gusts]]", "A discrete gust "
            "W = (A/2)(1 - cos(2 pi s / l)) for 0 <= s <= l, with s the altitude above the "
            "onset (length l) or the time since the onset (duration l).", (
        _k("amplitude", _N, "m/s", REQUIRED, "finite", "Peak A."),
        _k("length", _N, "m", "or duration", "> 0", "Gust length in altitude."),
        _k("duration", _N, "s", "or length", "> 0", "Gust duration."),
        _k("onset_altitude", _N, "m", "or onset_time", "finite", "Start altitude."),
        _k("onset_time", _N, "s", "or onset_altitude", "finite", "Start time."),
    )),
    Section("scenario.requirements", "[requirements]", "Time-response limits; a peak above "
            "a limit is a violation (``gnc-slosh simulate`` exits 1).", (
        _k("max_q_alpha", _N, "Pa rad", "none", "> 0", "Largest |q alpha|."),
        _k("q_alpha_envelope", _T, "-", "none", "", "q alpha limit vs Mach or time."),
        _k("max_delta_tvc", _N, "rad", "none", "> 0", "Largest |delta_tvc|."),
        _k("max_delta_tvc_rate", _N, "rad/s", "none", "> 0", "Largest gimbal rate."),
        _k("max_slosh_angle", _N, "rad", "none", "> 0", "Largest active pendulum angle."),
        _k("max_attitude_error", _N, "rad", "none", "> 0", "Largest |theta|."),
        _k("max_alpha", _N, "rad", "none", "> 0", "Largest |alpha|."),
        _k("max_lateral_accel", _N, "m/s^2", "none", "> 0",
           "Largest lateral acceleration at the indicator station."),
        _k("max_drift", _N, "m", "none", "> 0", "Largest |z| (lateral drift)."),
        _k("max_drift_rate", _N, "m/s", "none", "> 0", "Largest |z_dot|."),
    )),
    Section("scenario.requirements.q_alpha_envelope", "[requirements.q_alpha_envelope]",
            "The q alpha limit, linear in its abscissa and held beyond its ends.", (
        _k("mach", _L, "-", "or time", "increasing", "Mach breakpoints."),
        _k("time", _L, "s", "or mach", "increasing", "Time breakpoints."),
        _k("q_alpha", _L, "Pa rad", REQUIRED, "> 0; 1 or len(abscissa) entries", "Limit."),
    )),
    Section("scenario.integration", "[integration]", "The fixed-step RK4 integrator: the "
            "step is the frame divided into the fewest substeps that keep omega h <= 0.1 "
            "for the fastest bending or slosh mode and <= 0.25 for the servo, and place the "
            "delay on a substep.", (
        _k("max_step", _N, "s", "automatic", "> 0", "Cap on the step."),
    )),
    Section("coefficient_vehicle", "top level", "A vehicle in coefficient form "
            "(Greensite-type linear plant tabulated against time; "
            ":mod:`gnc_slosh.description.coefficients`); stations in m from its CG.", (
        _k("name", _S, "-", REQUIRED, "", "Vehicle name shown in reports."),
        _k("coefficients", _S, "-", REQUIRED, "a CSV file",
           "Coefficient table, relative to the vehicle file's folder."),
        _k("provenance", _T, "-", REQUIRED, "", "Where the numbers come from "
           "(the keys of a vehicle file's [provenance])."),
        _k("engine", _T, "-", REQUIRED, "", "Gimballed engine."),
        _k("imu", _T, "-", REQUIRED, "", "Inertial measurement unit."),
        _k("bending", _A, "-", "none", "one per mode of the CSV", "Bending modes, [[bending]]."),
    )),
    Section("coefficient_vehicle.engine", "[engine]", "The gimbal lever arm: the one length the "
            "coefficients leave free (it scales the equivalent inertia and centre of pressure).", (
        _k("gimbal_station", _N, "m", REQUIRED, "< 0", "Station of the gimbal from the CG."),
        _k("max_deflection", _N, "rad", REQUIRED, "in (0, pi/2)", "Deflection limit."),
    )),
    Section("coefficient_vehicle.imu", "[imu]", "The inertial measurement unit.", (
        _k("station", _N, "m", REQUIRED, "finite", "Station of the IMU from the CG."),
    )),
    Section("coefficient_vehicle.bending", "[[bending]]", "A bending mode whose columns the CSV "
            "holds.", (
        _k("name", _S, "-", REQUIRED, "a mode of the CSV", "Mode name (``<mode>`` of the columns)."),
        _k("damping_ratio", _N, "-", REQUIRED, ">= 0", "Structural damping ratio."),
    )),
    Section("coefficients", "columns", "The coefficient CSV of a coefficient vehicle: ``#`` "
            "lines are provenance comments, then the header, each column ``name [unit]`` in "
            "SI units only; per-mode columns are ``<name>:<mode> [unit]``.  Values are "
            "interpolated linearly in time.", (
        _k("time", _N, "s", REQUIRED, "increasing, >= 2 rows", "Flight time."),
        _k("airspeed", _N, "m/s", REQUIRED, ">= 0; > 0 where mu_alpha or a1 is not 0",
           "V in alpha = theta + (z_dot - v_w)/V."),
        _k("mu_alpha", _N, "1/s^2", REQUIRED, "0 where a1 is 0",
           "theta'' per rad of angle of attack."),
        _k("mu_c", _N, "1/s^2", REQUIRED, "> 0", "theta'' per rad of TVC deflection."),
        _k("a1", _N, "1/s", REQUIRED, "0 where mu_alpha is 0",
           "z'' = a1 V alpha + a4 theta + a3 delta."),
        _k("a3", _N, "m/s^2", REQUIRED, "> 0", "z'' per rad of TVC deflection."),
        _k("a4", _N, "m/s^2", REQUIRED, "finite", "z'' per rad of attitude (-Gamma)."),
        _k("thrust", _N, "N", REQUIRED, "> 0", "Gimballed (control) thrust T_c."),
        _k("dynamic_pressure", _N, "Pa", REQUIRED, ">= 0", "Dynamic pressure (q-alpha)."),
        _k("mach", _N, "-", REQUIRED, ">= 0", "Mach number (envelopes)."),
        _k("altitude", _N, "m", REQUIRED, "finite", "Altitude (winds)."),
        _k("bending_omega:<mode>", _N, "rad/s", "none", "> 0", "Bending frequency."),
        _k("bending_forcing:<mode>", _N, "m/s^2", "with the mode", "finite",
           "q'' per rad of TVC (unit generalised mass)."),
        _k("bending_sigma_imu:<mode>", _N, "1/m", "with the mode", "finite",
           "IMU slope: theta_imu = theta - sigma_imu q."),
        _k("bending_phi_imu:<mode>", _N, "-", "with the mode", "finite",
           "IMU displacement (recorded, not used by the models)."),
    )),
]

#: Every section by its dotted name (``"vehicle.tanks"``, ``"controller.gains"``, ...).
SCHEMA: dict[str, Section] = {}
for _s in _SECTIONS:
    SCHEMA[_s.file if _s.title in ("top level", "columns") else
           f"{_s.file.split('.')[0]}.{_s.title.strip('[]')}"] = _s
del _s


def section(name: str) -> Section:
    """The :class:`Section` of dotted ``name`` (a key of :data:`SCHEMA`).

    Parameters
    ----------
    name : str
        Dotted section name, such as ``"vehicle.tanks"`` or ``"controller.gains"``.

    Returns
    -------
    Section
        Its keys, with type, unit, default and rule.

    Raises
    ------
    KeyError
        ``name`` is not a section of :data:`SCHEMA`.
    """
    return SCHEMA[name]


def keys(name: str) -> tuple[str, ...]:
    """The accepted keys of section ``name``, in file order.

    Parameters
    ----------
    name : str
        Dotted section name (a key of :data:`SCHEMA`).

    Returns
    -------
    tuple of str
        The key (or column) names.

    Raises
    ------
    KeyError
        ``name`` is not a section of :data:`SCHEMA`.
    """
    return SCHEMA[name].names


_FILES = {"vehicle": "Vehicle file (TOML)", "controller": "Controller file (TOML)",
          "trajectory": "Trajectory file (CSV)", "dispersions": "Dispersion file (TOML)",
          "requirements": "Tuning requirements file (TOML)",
          "scenario": "Simulation scenario file (TOML)",
          "coefficient_vehicle": "Vehicle file in coefficient form (TOML)",
          "coefficients": "Coefficient table (CSV)"}


#: The units a column of an output table (CSV) may carry, and what each is used for.  Every
#: CSV the commands write names each column ``<quantity>[:<mode>[:<actuator>]] [<unit>]``
#: (:data:`OUTPUT_COLUMN`); tests/test_outputs.py checks every writer against this table.
OUTPUT_UNITS = {
    "s": "time, delay margin",
    "m": "station, length, altitude",
    "kg": "mass",
    "kg m^2": "moment of inertia",
    "m/s": "speed",
    "m/s^2": "acceleration",
    "N": "force",
    "N/rad": "force slope",
    "Pa": "pressure",
    "rad/s": "angular frequency",
    "dB": "gain and gain margin, 20 log10 of the ratio",
    "deg": "phase margin",
    "-": "dimensionless (ratio, disk margin, scale factor, Mach number), count, flag "
         "(0/1) or text",
}

#: Pattern of an output column name (a regular expression).
OUTPUT_COLUMN = r"^[A-Za-z_][A-Za-z0-9_.*]*(:[A-Za-z0-9_.*\-]+)* \[(?P<unit>[^\]]+)\]$"


def output_column(name: str) -> str:
    """The unit of the output column ``name`` (``"gain_margin_upper [dB]"`` -> ``"dB"``).

    Parameters
    ----------
    name : str
        A column name of a CSV the commands write.

    Returns
    -------
    str
        Its unit, a key of :data:`OUTPUT_UNITS`.

    Raises
    ------
    ValueError
        A name not of the form ``<quantity> [<unit>]`` or with another unit.
    """
    import re
    m = re.match(OUTPUT_COLUMN, name)
    if m is None or m.group("unit") not in OUTPUT_UNITS:
        raise ValueError(f"output column {name!r}: must be '<quantity>[:<mode>[:<actuator>]] "
                         f"[<unit>]' with a unit of {', '.join(OUTPUT_UNITS)}")
    return m.group("unit")


def _outputs_reference() -> list[str]:
    out = [".. _format-outputs:", "", "Output tables (CSV)", "-------------------", "",
           "Every CSV the commands write (``danger_zone.csv``, ``margins.csv``, ``bands.csv``, "
           "``samples.csv``, ``verification.csv``, ``properties --csv``) has one header row; "
           "each column is named ``<quantity>[:<mode>[:<actuator>]] [<unit>]``, e.g. "
           "``gain_margin_upper [dB]``, ``phase_margin [deg]``, ``delay_margin [s]``, "
           "``omega_pole:LOX_1:tvc [rad/s]``.  Quantities are SI except gains and gain margins "
           "(dB) and phase margins (deg), the units of the requirements; the JSON files keep "
           "ratios and radians and say so.  The units in use:", "",
           ".. list-table::", "   :header-rows: 1", "   :widths: 20 80", "",
           "   * - unit", "     - used for"]
    for unit, doc in OUTPUT_UNITS.items():
        out += [f"   * - ``[{unit}]``", f"     - {_cell(doc)}"]
    return out + [""]


_NONE = "\u2014"   # an em dash: no unit ("-" would open a nested list in a list-table)


def _cell(text: str) -> str:
    return text.replace("|", "\\|") if text else ""


def format_reference() -> str:
    """The file-format reference (reStructuredText) generated from :data:`SCHEMA`.

    Returns
    -------
    str
        The text of ``docs/reference/file_formats.rst``: one section per file kind, one
        list-table of keys per table.
    """
    out = [".. This file is generated from gnc_slosh/description/schema.py; do not edit.", "",
           "File formats", "============", "",
           "Every key each reader accepts, with its type, unit, default and rule.  A key not "
           "listed is an error naming the closest valid key.  Generated from "
           ":mod:`gnc_slosh.description.schema`, the table the readers check keys against.", ""]
    for file, title in _FILES.items():
        out += [title, "-" * len(title), ""]
        for name, sec in SCHEMA.items():
            if name.split(".")[0] != file:
                continue
            head = sec.title if sec.title not in ("top level", "columns") else \
                ("Top-level keys" if sec.title == "top level" else "Columns")
            out += [f".. _format-{name.replace('.', '-')}:", "", head, "~" * len(head), "",
                    sec.doc, "",
                    ".. list-table::", "   :header-rows: 1", "   :widths: 18 12 10 14 18 28",
                    "", "   * - key", "     - type", "     - unit", "     - default",
                    "     - rule", "     - meaning"]
            for k in sec.keys:
                out += [f"   * - ``{k.name}``", f"     - {_cell(k.type)}",
                        f"     - {_cell(k.unit) if k.unit != '-' else _NONE}",
                        f"     - {_cell(k.default)}",
                        f"     - {_cell(k.rule)}", f"     - {_cell(k.doc)}"]
            out.append("")
        if file == "dispersions":
            out += [".. _format-dispersions-targets:", "", "Targets", "~~~~~~~", "",
                    "The values ``target`` accepts.  ``scale`` multiplies the nominal value "
                    "(nominal sample 1), ``offset`` adds to it (nominal 0), ``value`` replaces "
                    "it.  ``<tank>`` is a tank name or ``*`` (every tank, one common factor), "
                    "``<mode>`` a bending-mode name or ``*``.", "",
                    ".. list-table::", "   :header-rows: 1", "   :widths: 30 10 10 50", "",
                    "   * - target", "     - kind", "     - unit", "     - perturbs"]
            for name, (kind, unit, doc) in DISPERSION_TARGETS.items():
                out += [f"   * - ``{name}``", f"     - {kind}",
                        f"     - {unit if unit != '-' else _NONE}", f"     - {_cell(doc)}"]
            out.append("")
    out += _outputs_reference()
    return "\n".join(out) + "\n"
