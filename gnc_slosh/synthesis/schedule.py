r"""Attitude-loop design at several flight points and gain scheduling.

The design model of one frozen-time point is the pitch-plane model
(:func:`gnc_slosh.models.pitch_plane_model`, slosh pendula and bending
included) driven through the TVC servo and a Padé approximation of the loop
delay; the loop is broken at the plant input ``delta_tvc``, where the margins
tools (:mod:`gnc_slosh.analysis.loop`) break it.  The controller is the
project's control law (:mod:`gnc_slosh.description.controller`)

.. math:: \delta_{cmd} = -F(s)\,[K_\theta\,\theta_{imu} + K_{\dot\theta}\,\dot\theta_{imu}]

with :math:`F` a unit-DC-gain second-order section, i.e. the tunable block
``Gain(1, 2)`` in series with unit-DC-gain sections (:func:`attitude_block`) with :math:`u = K y` and
:math:`(K_\theta, K_{\dot\theta}) = -D_{gain}`.

Notes
-----
With an input disturbance :math:`d` injected at ``delta_tvc`` and
:math:`L = -e^{-s\tau}A(s)K(s)P_y(s)` the loop transfer at that point,
:math:`\delta_{tvc} = S d` with :math:`S = 1/(1 + L)`, and the return signal
:math:`\delta_{ret} = \delta_{tvc} - d = -T d`.  The generalised plant has
the outputs

* :math:`z_{disk} = \alpha_{req}(\delta_{tvc} - d/2) = \alpha_{req}(S - \tfrac12) d`:
  the symmetric disk margin is :math:`\alpha = 1/\|S - \tfrac12\|_\infty`
  (Seiler, Packard & Gahinet 2020, "An introduction to disk margins", IEEE
  Control Systems 40(5), Eq. (10) with skew 0), so
  :math:`\|z_{disk}\| \le 1 \Leftrightarrow \alpha \ge \alpha_{req}`; the
  default :math:`\alpha_{req} = 2/3` guarantees 6 dB gain margin both ways and
  :math:`2\arctan(\alpha/2) = 36.9°` phase margin simultaneously;
* :math:`z_S = W_S \delta_{tvc}` (low-frequency disturbance rejection) and
  :math:`z_T = W_T \delta_{ret}` (closed-loop bandwidth, EUCASS 2023's use of
  the complementary-sensitivity weight to keep away from the slosh modes).

Gains are designed at the breakpoints and interpolated linearly in time by
:class:`gnc_slosh.description.controller.GainSchedule` (never extrapolated).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import control
import numpy as np
from numpy.typing import ArrayLike

from .. import conventions as cv
from .._compare import ArrayEq
from .._core.pitch.actuator import servo_matrices
from .._core.linalg.delay import pade_matrices
from .._core.pitch.interconnect import coupled_states, series as _series
from ..description.servo import Servo, servo_argument
from ..errors import InputError
from ..models.stack import pitch_plane_models
from ..properties import frozen_time_properties
from . import tunable
from .hinfstruct import HinfStructResult, hinfstruct
from .weights import complementary_weight

if TYPE_CHECKING:
    from ..description.controller import Controller
    from ..description.vehicle import Vehicle

#: The deprecated servo argument ``actuator=(omega, damping_ratio)`` (rad/s, None: no servo;
#: -, None: first order), with ``delay=``: pass ``servo=``, a :class:`Servo`, instead.
LegacyServo = tuple[float | None, float | None]

__all__ = ["attitude_design_plant", "attitude_block", "initial_pd", "initial_notched",
           "design_point", "section_bounds", "ScheduledDesign", "design_schedule",
           "scheduled_controller", "default_t_weight", "design_model_times",
           "schedule_neighbours"]

#: Measurements of the attitude loop.
SENSORS = (cv.THETA_IMU, cv.THETA_DOT_IMU)


def _servo_delay(servo: Servo, pade_order):
    """Servo then Padé delay, ``(A, B, C, D)``: the return path ``u -> delta_ret``."""
    if pade_order not in (1, 2):
        raise InputError("attitude_design_plant", "pade_order", pade_order, "must be 1 or 2")
    act = servo_matrices(*servo.dynamics, rate_state=True)
    if servo.delay == 0:
        return act
    # the companion realisation the bundled designs were computed with (see pade_matrices)
    return _series(act, pade_matrices(servo.delay, pade_order, realisation="companion"))


def attitude_design_plant(model: control.StateSpace, *, servo: Servo | None = None,
                          pade_order: int = 2, disk_alpha: float = 2.0 / 3.0,
                          W_S: control.StateSpace | None = None,
                          W_T: control.StateSpace | None = None,
                          W_KS: control.StateSpace | None = None,
                          actuator: LegacyServo | None = None,
                          delay: float | None = None) -> control.StateSpace:
    r"""Generalised plant of the attitude loop broken at ``delta_tvc`` (module Notes).

    Parameters
    ----------
    model : control.StateSpace
        Pitch-plane model with input ``delta_tvc`` and outputs ``theta_imu``,
        ``theta_dot_imu``.
    servo : Servo or None
        The servo and the loop delay (:class:`gnc_slosh.description.Servo`; None: ideal, no
        delay): second order :math:`\omega^2/(s^2 + 2\zeta\omega s + \omega^2)`, first order
        :math:`\omega/(s + \omega)` without a damping ratio, unit gain without ``omega``
        (:func:`gnc_slosh._core.pitch.actuator.servo_matrices`); the delay approximated by the
        all-pass Padé approximant of order ``pade_order``
        (:func:`gnc_slosh._core.linalg.delay.pade_matrices`).
    pade_order : {1, 2}
    disk_alpha : float
        Required symmetric disk margin :math:`\alpha_{req}` (> 0).
    W_S, W_T, W_KS : control.StateSpace or None
        SISO weights on :math:`S` (output ``z_S``), :math:`T` (``z_T``) and on
        the controller output (``z_KS = W_KS delta_tvc_cmd``, roll-off of the
        controller beyond the servo bandwidth), see :mod:`.weights`.
    actuator : (float or None, float or None), optional
        Deprecated: the servo ``(omega, damping_ratio)`` (use ``servo``).
    delay : float, optional
        Deprecated: the loop delay, s (use ``servo``).

    Returns
    -------
    control.StateSpace
        Inputs ``d_tvc`` (disturbance at the plant input) and
        ``delta_tvc_cmd``; outputs ``z_disk``, [``z_S``], [``z_T``], [``z_KS``],
        ``theta_imu``, ``theta_dot_imu``.  States of the pitch-plane model that
        influence nothing (``z``; ``z_dot`` without aerodynamics) are removed:
        they are exactly decoupled from the attitude loop.
    """
    servo = servo_argument("attitude_design_plant", servo, actuator, delay)
    if not isinstance(model, control.StateSpace):
        raise InputError("attitude_design_plant", "model", type(model).__name__,
                         "must be a control.StateSpace (pitch_plane_model)")
    from ..models.pitch_plane import require_signals
    require_signals(model, "attitude_design_plant", outputs=SENSORS, inputs=(cv.DELTA_TVC,))
    if not (np.isfinite(disk_alpha) and 0 < disk_alpha < 2):
        raise InputError("attitude_design_plant", "disk_alpha", disk_alpha, "must be in (0, 2)")
    j = model.input_labels.index(cv.DELTA_TVC)
    ii = [model.output_labels.index(s) for s in SENSORS]
    A = np.asarray(model.A, dtype=float)
    b = np.asarray(model.B, dtype=float)[:, [j]]
    Cy = np.asarray(model.C, dtype=float)[ii]
    dy = np.asarray(model.D, dtype=float)[ii][:, [j]]
    keep = coupled_states(A, Cy)
    A, b, Cy = A[np.ix_(keep, keep)], b[keep], Cy[:, keep]
    # u -> servo -> delay = return signal delta_ret
    Ac, Bc, Cc, Dc = _servo_delay(servo, pade_order)
    weights = []
    tags = {"tvc": "S", "ret": "T", "cmd": "KS"}
    for W, sig in ((W_S, "tvc"), (W_T, "ret"), (W_KS, "cmd")):
        if W is not None:
            if not isinstance(W, control.StateSpace) or W.ninputs != 1 or W.noutputs != 1:
                raise InputError("attitude_design_plant", "W_" + tags[sig],
                                 W, "must be a SISO control.StateSpace")
            weights.append((np.asarray(W.A, float), np.asarray(W.B, float),
                            np.asarray(W.C, float), np.asarray(W.D, float), sig))
    n, nc = A.shape[0], Ac.shape[0]
    nws = [w[0].shape[0] for w in weights]
    N = n + nc + sum(nws)
    # signals as rows over [x, xc, xw..., d, u]:  delta_ret = Cc xc + Dc u, delta_tvc = d + ret
    ret = np.zeros((1, N + 2))
    ret[0, n:n + nc], ret[0, N + 1] = Cc[0], Dc[0, 0]
    tvc = ret.copy()
    tvc[0, N] = 1.0
    Abig = np.zeros((N, N + 2))
    Abig[:n, :n] = A
    Abig[:n] += b @ tvc
    Abig[n:n + nc, n:n + nc] = Ac
    Abig[n:n + nc, N + 1] = Bc[:, 0]
    rows_z, names_z = [], []
    zd = disk_alpha * (tvc.copy())
    zd[0, N] -= disk_alpha * 0.5
    rows_z.append(zd)
    names_z.append("z_disk")
    cmd = np.zeros((1, N + 2))
    cmd[0, N + 1] = 1.0
    k = n + nc
    for (Aw, Bw, Cw, Dw, sig), nw in zip(weights, nws):
        src = {"tvc": tvc, "ret": ret, "cmd": cmd}[sig]
        Abig[k:k + nw, k:k + nw] = Aw
        Abig[k:k + nw] += Bw @ src
        zr = Dw @ src
        zr[0, k:k + nw] += Cw[0]
        rows_z.append(zr)
        names_z.append("z_" + tags[sig])
        k += nw
    yrows = np.zeros((len(SENSORS), N + 2))
    yrows[:, :n] = Cy
    yrows += dy @ tvc
    Cbig = np.vstack(rows_z + [yrows])
    states = [s for s, kp in zip(model.state_labels, keep) if kp] + \
        [f"actuator_delay_x{i}" for i in range(nc)] + [f"weight_x{i}" for i in range(sum(nws))]
    return control.ss(Abig[:, :N], Abig[:, N:], Cbig[:, :N], Cbig[:, N:],
                      inputs=["d_tvc", cv.DELTA_TVC_CMD], outputs=names_z + list(SENSORS),
                      states=states, name="attitude_design")


def attitude_block(sections: int = 2) -> tunable.Block:
    """Tunable attitude controller ``y = [theta_imu, theta_dot_imu] -> delta_tvc_cmd``.

    ``Gain(1, 2)`` followed by ``sections`` unit-DC-gain second-order sections
    (``SecondOrderFilter(positive_damping=True)``), nested as
    ``Series(Series(Gain, F1), F2)``.

    Parameters
    ----------
    sections : {0, 1, 2, 3}, optional
        Number of second-order sections after the gains.

    Returns
    -------
    tunable.Block
        The block; its parameters are the two gains (rad/rad, s) then
        ``(log omega_z, log zeta_z, log omega_p, log zeta_p)`` of each section.

    Raises
    ------
    InputError
        ``sections`` not 0 to 3.
    """
    if sections not in (0, 1, 2, 3):
        raise InputError("attitude_block", "sections", sections, "must be 0, 1, 2 or 3")
    blk: tunable.Block = tunable.Gain(1, 2)
    for _ in range(sections):
        blk = tunable.Series(blk, tunable.SecondOrderFilter(positive_damping=True))
    return blk


def initial_pd(model: control.StateSpace, *, omega_n: float = 2.0, zeta: float = 0.7,
               omega_filter: float | None = None, sections: int = 2) -> np.ndarray:
    r"""Start parameters of :func:`attitude_block` from a rigid-body PD placement.

    With :math:`\ddot\theta = \mu_\alpha\theta + \mu_c\delta` (``A[theta_dot,
    theta]`` and ``B[theta_dot, delta_tvc]`` of the model) and
    :math:`\delta = -(K_\theta\theta + K_{\dot\theta}\dot\theta)`, the closed
    loop :math:`s^2 + \mu_c K_{\dot\theta}s + \mu_c K_\theta - \mu_\alpha` has
    natural frequency ``omega_n`` and damping ``zeta`` for
    :math:`K_\theta = (\omega_n^2 + \mu_\alpha)/\mu_c`,
    :math:`K_{\dot\theta} = 2\zeta\omega_n/\mu_c`.  The sections start as
    mild lag sections (zero at twice the pole) with poles at ``omega_filter``
    (default ``10 omega_n``) and twice that.

    Parameters
    ----------
    model : control.StateSpace
        Pitch-plane model with states ``theta``, ``theta_dot`` and input ``delta_tvc``.
    omega_n : float, optional
        Natural frequency of the rigid-body closed loop, rad/s.
    zeta : float, optional
        Its damping ratio.
    omega_filter : float, optional
        Pole frequency of the first section, rad/s (each further section doubles it).
    sections : int, optional
        Number of sections (as :func:`attitude_block`).

    Returns
    -------
    ndarray, shape (2 + 4 sections,)
        Parameter vector of :func:`attitude_block`.

    Raises
    ------
    InputError
        A model whose TVC has no pitch authority (:math:`\\mu_c = 0`).
    """
    i, k = model.state_labels.index(cv.THETA_DOT), model.state_labels.index(cv.THETA)
    mu_a = float(np.asarray(model.A)[i, k])
    mu_c = float(np.asarray(model.B)[i, model.input_labels.index(cv.DELTA_TVC)])
    if mu_c == 0:
        raise InputError("initial_pd", "model", "mu_c = 0", "TVC has no pitch authority")
    kt, kq = (omega_n**2 + mu_a) / mu_c, 2 * zeta * omega_n / mu_c
    wf = 10 * omega_n if omega_filter is None else omega_filter
    sec = tunable.SecondOrderFilter(positive_damping=True)
    parts = [tunable.Gain(1, 2).pack([[-kt, -kq]])]
    parts += [sec.pack(omega_z=2 * wf * 2**i, zeta_z=0.7, omega_p=wf * 2**i, zeta_p=0.7)
              for i in range(sections)]
    return np.concatenate(parts)


def initial_notched(model: control.StateSpace, bands: Sequence[tuple[float, float]], *,
                    omega_n: float = 2.0, zeta: float = 0.7, omega_lowpass: float = 10.0,
                    zeta_notch: float = 1e-3, sections: int = 2,
                    omega_max: float = 400.0) -> np.ndarray:
    r"""Start parameters of :func:`attitude_block` for gain-stabilised bands: the rigid-body PD of
    :func:`initial_pd`, a notch on each lightly damped mode of ``model`` inside ``bands`` and
    low-pass sections for the rest.

    The notch on a mode of damped frequency :math:`\omega_b` is the unit-DC-gain section
    :math:`(s^2 + 2\zeta_n\omega_b s + \omega_b^2)/(s^2 + 1.4\,\omega_b s + \omega_b^2)`,
    of depth :math:`\zeta_n/0.7` at :math:`\omega_b`; a low-pass section has its poles at
    ``omega_lowpass`` (damping 0.5, each further one an octave higher) and its zeros at
    0.99 ``omega_max`` (just inside the upper frequency bound of :func:`section_bounds`).
    At most ``sections - 1`` notches are placed when ``sections > 1`` (one section stays a
    low-pass), the modes with the smallest damping first.

    Parameters
    ----------
    model : control.StateSpace
        Pitch-plane model, as for :func:`initial_pd`.
    bands : sequence of (float, float)
        Gain-stabilised bands ``(omega_min, omega_max)``, rad/s.
    omega_n, zeta : float
        Rigid-body closed-loop natural frequency (rad/s) and damping of the PD.
    omega_lowpass : float
        Pole frequency of the first low-pass section, rad/s.
    zeta_notch : float
        Numerator damping of the notches.
    sections : int
        Number of sections (as :func:`attitude_block`).
    omega_max : float
        Upper section frequency bound, rad/s (as :func:`section_bounds`).

    Returns
    -------
    ndarray, shape (2 + 4 sections,)
        Parameter vector of :func:`attitude_block`.
    """
    lam = np.linalg.eigvals(np.asarray(model.A, float))
    lam = lam[lam.imag > 0]
    zeta_m = -lam.real / np.abs(lam)
    wd = lam.imag
    inside = np.zeros(lam.size, bool)
    for a, b in bands:
        inside |= (wd >= a) & (wd <= b)
    sel = np.flatnonzero(inside & (zeta_m < 0.05))
    modes = wd[sel[np.argsort(zeta_m[sel])]]
    n_notch = min(modes.size, sections - 1 if sections > 1 else sections)
    sec = tunable.SecondOrderFilter(positive_damping=True)
    parts = [initial_pd(model, omega_n=omega_n, zeta=zeta, sections=0)]
    parts += [sec.pack(omega_z=w, zeta_z=zeta_notch, omega_p=w, zeta_p=0.7)
              for w in np.sort(modes[:n_notch])]
    parts += [sec.pack(omega_z=0.99 * omega_max, zeta_z=1.0, omega_p=omega_lowpass * 2.0**i,
                       zeta_p=0.5)
              for i in range(sections - n_notch)]
    return np.concatenate(parts)


@dataclass(frozen=True, eq=False)
class ScheduledDesign(ArrayEq):
    """Designs at the breakpoints of a schedule.

    Attributes
    ----------
    times : ndarray, shape (K,)
        Design (breakpoint) times, s.
    thetas : ndarray, shape (K, n_params)
        Tuned parameters of :func:`attitude_block` at each breakpoint.
    gammas : ndarray, shape (K,)
        Verified worst-case closed-loop norm of each design (over its plants).
    disk_margins : ndarray, shape (K,)
        Guaranteed symmetric disk margin at the design plants,
        :math:`\\alpha \\ge \\alpha_{req}/\\gamma`.
    results : tuple of HinfStructResult
    controller : gnc_slosh.description.controller.Controller
        The scheduled controller (gains and filter interpolated in time).
    """

    times: np.ndarray
    thetas: np.ndarray
    gammas: np.ndarray
    disk_margins: np.ndarray
    results: tuple
    controller: object


def _cap_fast_poles(theta, pole_max):
    """Parameters of attitude_block with each overdamped section's fast pole capped."""
    th = np.array(theta, dtype=float)
    for j in range(2, th.size, 4):
        wp, zp = np.exp(th[j + 2]), np.exp(th[j + 3])
        if zp <= 1.0:
            continue
        r = np.sqrt(zp**2 - 1.0)
        p1, p2 = wp * (zp - r), min(wp * (zp + r), pole_max)
        p1 = min(p1, 0.5 * p2)
        w2 = np.sqrt(p1 * p2)
        th[j + 2], th[j + 3] = np.log(w2), np.log((p1 + p2) / (2.0 * w2))
    return th


def scheduled_controller(times: ArrayLike, thetas: ArrayLike, *, servo: Servo | None = None,
                         name: str = "hinfstruct scheduled attitude controller",
                         requirements: Mapping[str, float] | None = None,
                         source: str = "gnc_slosh.synthesis.design_schedule (hinfstruct)",
                         actuator: LegacyServo | None = None,
                         delay: float | None = None) -> Controller:
    """The project's :class:`~gnc_slosh.description.controller.Controller` of a schedule.

    Parameters
    ----------
    times : array_like, shape (K,)
        Breakpoints, s.
    thetas : array_like, shape (K, n_params)
        Parameters of :func:`attitude_block` at the breakpoints.
    servo : Servo or None
        The servo and the loop delay written into it (None: ideal, no delay).
    name : str, optional
        Name of the controller.
    requirements : dict, optional
        ``[requirements]`` table (default 6 dB / 30 deg).
    source : str, optional
        ``[provenance] source`` of the controller: what made it.
    actuator, delay : optional
        Deprecated form of ``servo`` (as in :func:`attitude_design_plant`).

    Returns
    -------
    gnc_slosh.description.controller.Controller
        Gains and filter sections interpolated linearly between the breakpoints, with the
        servo and delay given (validated as a controller file is).

    Raises
    ------
    InputError
        ``thetas`` not of shape ``(K, 2 + 4 n_sections)``.
    """
    from ..description.controller import controller_from_dict

    servo = servo_argument("scheduled_controller", servo, actuator, delay)
    t = np.asarray(times, float)
    th = np.atleast_2d(np.asarray(thetas, float))
    n_sec = (th.shape[1] - 2) // 4 if th.ndim == 2 else -1
    if th.shape[0] != t.size or n_sec < 0 or th.shape[1] != 2 + 4 * n_sec:
        raise InputError("scheduled_controller", "thetas", th.shape,
                         f"must have shape ({t.size}, 2 + 4 n_sections) (attitude_block)")
    D = th[:, :2]
    filters = []
    for i in range(n_sec):
        f = th[:, 2 + 4 * i:6 + 4 * i]
        filters.append({"kind": "section", "time": t.tolist(),
                        "omega_zero": np.exp(f[:, 0]).tolist(),
                        "zeta_zero": np.exp(f[:, 1]).tolist(),
                        "omega_pole": np.exp(f[:, 2]).tolist(),
                        "zeta_pole": np.exp(f[:, 3]).tolist()})
    data = {
        "name": name, "delay": servo.delay,
        "provenance": {"source": str(source)},
        "gains": {"time": t.tolist(), "attitude": (-D[:, 0]).tolist(),
                  "rate": (-D[:, 1]).tolist()},
        "filters": filters,
        "requirements": requirements or {"gain_margin_db": 6.0, "phase_margin_deg": 30.0},
    }
    if servo.omega is not None:
        data["actuator"] = {"omega": servo.omega} | (
            {"damping_ratio": servo.damping_ratio} if servo.damping_ratio is not None
            else {"order": 1})
    return controller_from_dict(data, source="<design_schedule>")


def section_bounds(sections: int, omega_max: float = 400.0,
                   zeta_max: float = 20.0, zeta_min: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    r"""Parameter bounds of :func:`attitude_block`: implementable sections,
    ``zeta_min`` :math:`\le \zeta \le` ``zeta_max``, 0.05 rad/s :math:`\le \omega \le`
    ``omega_max``; gains within :math:`e^{\pm 100}`.

    Parameters
    ----------
    sections : int
        Number of sections.
    omega_max : float
        Largest section frequency, rad/s.
    zeta_max : float
        Largest section damping ratio.
    zeta_min : float
        Smallest section damping ratio (numerator and denominator; default 1e-4: notches as
        deep as a lightly damped mode; larger values keep notches broad, robust to the
        frequency of the mode they attenuate).

    Returns
    -------
    lower, upper : ndarray, shape (2 + 4 sections,)
    """
    lo = np.concatenate([[-100.0, -100.0]]
                        + [np.log([0.05, zeta_min, 0.05, zeta_min])] * sections)
    hi = np.concatenate([[100.0, 100.0]] + [np.log([omega_max, zeta_max] * 2)] * sections)
    return lo, hi


def default_t_weight(bandwidth: float = 8.0) -> control.StateSpace:
    """The default complementary-sensitivity weight of a design point.

    Parameters
    ----------
    bandwidth : float
        Crossover of the weight, rad/s.

    Returns
    -------
    control.StateSpace
        :func:`~gnc_slosh.synthesis.weights.complementary_weight` with peak 2 and high-frequency
        gain 0.5.

    Notes
    -----
    The one rule of :func:`design_schedule` (``bandwidth = 8``) and of ``gnc-slosh tune``
    (``design.bandwidth``); the weight itself is Skogestad & Postlethwaite 2005, Sec. 3.4.6.
    """
    return complementary_weight(bandwidth, peak=2.0, high_freq=0.5)


def schedule_neighbours(times: Iterable[float], t: float) -> list[float]:
    """The design times next to ``t`` in ``times`` (one each side, where there is one).

    Parameters
    ----------
    times : iterable of float
        Design times, s (``t`` among them).
    t : float
        The design time, s.

    Returns
    -------
    list of float
        The previous and the next design time, ascending.
    """
    ordered = sorted(times)
    i = ordered.index(t)
    return ordered[max(i - 1, 0):i] + ordered[i + 1:i + 2]


def design_model_times(t: float, neighbours: Iterable[float]) -> list[float]:
    """Times of the models one design point is designed for: the point, then halfway to each
    neighbour.

    Parameters
    ----------
    t : float
        The design time, s.
    neighbours : iterable of float
        Its neighbouring design times (:func:`schedule_neighbours`), s.

    Returns
    -------
    list of float
        ``[t, (t + s_1) / 2, ...]``, s.

    Notes
    -----
    The midpoints are where the linear interpolation of the schedule is furthest from both
    designs (the robustness of the interpolation, as in the gain scheduling of Rugh &
    Shamma 2000, Automatica 36(10), Sec. 4).
    """
    return [float(t)] + [0.5 * (float(t) + float(s)) for s in neighbours]


def design_point(models: list, theta0: np.ndarray, *, servo: Servo | None = None,
                 disk_alpha: float = 2.0 / 3.0, W_S: control.StateSpace | None = None,
                 W_T: control.StateSpace | None = None, starts: int = 3, seed: int = 0,
                 max_iter: int = 300, sections: int = 2, omega_max: float = 400.0,
                 zeta_max: float = 20.0, pole_max: float = 800.0,
                 penalty: Callable | None = None, deadline: float | None = None,
                 zeta_min: float = 1e-4,
                 actuator: LegacyServo | None = None,
                 delay: float | None = None) -> HinfStructResult:
    """One structured H-infinity design over ``models`` (a breakpoint and its neighbours).

    Parameters
    ----------
    models : list of control.StateSpace
        Pitch-plane models designed for together.
    theta0 : array_like
        Start parameters of :func:`attitude_block` (e.g. :func:`initial_pd`).
    servo : Servo or None
        The servo and the loop delay, as in :func:`attitude_design_plant`.
    disk_alpha : float
        Required disk margin of the objective.
    W_S, W_T : control.StateSpace or None
        Weights, used as given.
    starts, seed, max_iter : int
        Passed to :func:`hinfstruct`.
    sections : int
        Sections of :func:`attitude_block`.
    omega_max, zeta_max, pole_max : float
        As in :func:`design_schedule`.
    penalty : callable, optional
        Extra constraints, ``penalty(theta) -> (value, gradient)`` (e.g.
        :class:`gnc_slosh.synthesis.loopshape.LoopConstraints`), passed to
        :func:`hinfstruct`.
    deadline : float, optional
        A ``time.perf_counter()`` value, passed to both :func:`hinfstruct` runs.
    zeta_min : float
        Smallest section damping ratio (:func:`section_bounds`).
    actuator, delay : optional
        Deprecated form of ``servo`` (as in :func:`attitude_design_plant`).

    Returns
    -------
    HinfStructResult
        The bounded design (the unconstrained optimum, its fast real section poles capped at
        ``pole_max`` and re-optimised within :func:`section_bounds`).
    """
    servo = servo_argument("design_point", servo, actuator, delay)
    blk = attitude_block(sections)
    lo, hi = section_bounds(sections, omega_max, zeta_max, zeta_min)
    plants = [attitude_design_plant(m, servo=servo, disk_alpha=disk_alpha, W_S=W_S, W_T=W_T)
              for m in models]
    r: HinfStructResult = hinfstruct(plants, blk, nmeas=2, ncon=1, starts=starts, seed=seed,
                                     theta0=np.clip(theta0, lo, hi), max_iter=max_iter,
                                     init_scale=0.3, penalty=penalty, deadline=deadline)
    # the unconstrained optimum may place a section pole far beyond any sampling rate:
    # cap the fast real pole (keeping the slow one) and re-optimise inside the bounds
    return hinfstruct(plants, blk, nmeas=2, ncon=1, starts=1,
                      theta0=np.clip(_cap_fast_poles(r.theta, pole_max), lo, hi),
                      max_iter=max_iter, theta_bound=(lo, hi), penalty=penalty,
                      deadline=deadline)


def design_schedule(vehicle: Vehicle, times: ArrayLike, *, servo: Servo | None = None,
                    disk_alpha: float = 2.0 / 3.0,
                    W_S: control.StateSpace | Literal[False] | None = None,
                    W_T: control.StateSpace | Literal[False] | None = None,
                    neighbours: bool = True, starts: int = 3, seed: int = 0, max_iter: int = 300,
                    omega_n: float = 2.0, sections: int = 2, omega_max: float = 400.0,
                    zeta_max: float = 20.0, pole_max: float = 800.0,
                    actuator: LegacyServo | None = None,
                    delay: float | None = None) -> ScheduledDesign:
    """Structured H-infinity attitude designs at ``times`` and their gain schedule.

    Parameters
    ----------
    vehicle : gnc_slosh.description.Vehicle
    times : array_like, shape (K,)
        Breakpoints, s (increasing, inside the trajectory).
    servo, disk_alpha
        As in :func:`attitude_design_plant`.
    W_S, W_T : control.StateSpace or False, optional
        As in :func:`attitude_design_plant`; ``False`` leaves the weight out.  The default
        ``W_T`` is ``complementary_weight(8.0, peak=2.0, high_freq=0.5)``, no ``W_S``.
    neighbours : bool
        Design each breakpoint for its own plant and the plants halfway to the
        neighbouring breakpoints (robustness of the interpolation).
    starts, seed, max_iter
        Passed to :func:`hinfstruct`; the first start is the previous
        breakpoint's design (the PD placement of :func:`initial_pd` at the
        first one).
    omega_n : float
        Natural frequency of the initial PD placement, rad/s.
    sections : int
        Number of second-order sections of :func:`attitude_block`.
    omega_max, zeta_max : float
        Upper bounds of the section frequencies (rad/s) and damping ratios
        of the final, bounded optimisation.
    pole_max : float
        Fast real section poles of the unconstrained design are capped at this
        frequency (rad/s) before the bounded re-optimisation.
    actuator, delay : optional
        Deprecated form of ``servo`` (as in :func:`attitude_design_plant`).

    Returns
    -------
    ScheduledDesign
    """
    servo = servo_argument("design_schedule", servo, actuator, delay)
    t = np.asarray(times, float).ravel()
    if t.size < 1 or np.any(np.diff(t) <= 0):
        raise InputError("design_schedule", "times", t.tolist(), "must be increasing")
    W_S = None if W_S is False else W_S
    W_T = default_t_weight() if W_T is None else (None if W_T is False else W_T)
    # every design plant's model from one stacked model: breakpoint k, then (with
    # neighbours) the points halfway to the previous and the next breakpoint
    model_times = [design_model_times(tk, schedule_neighbours(t.tolist(), tk) if neighbours
                                      else []) for tk in t.tolist()]
    flat = np.concatenate([np.asarray(m, float) for m in model_times])
    starts_at = np.cumsum([0] + [len(m) for m in model_times])
    pts = [list(range(a, b)) for a, b in zip(starts_at[:-1], starts_at[1:])]
    stack = pitch_plane_models(frozen_time_properties(vehicle, flat))
    thetas, gammas, results = [], [], []
    theta0 = None
    for k in range(t.size):
        models = [stack.at(i) for i in pts[k]]
        if theta0 is None:
            theta0 = initial_pd(models[0], omega_n=omega_n, sections=sections)
        r = design_point(models, theta0, servo=servo, disk_alpha=disk_alpha, W_S=W_S, W_T=W_T,
                         starts=starts, seed=seed, max_iter=max_iter, sections=sections,
                         omega_max=omega_max, zeta_max=zeta_max, pole_max=pole_max)
        thetas.append(r.theta)
        gammas.append(r.gamma)
        results.append(r)
        theta0 = r.theta
    th = np.array(thetas)
    g = np.array(gammas)
    ctrl = scheduled_controller(t, th, servo=servo)
    return ScheduledDesign(times=t, thetas=th, gammas=g, disk_margins=disk_alpha / g,
                           results=tuple(results), controller=ctrl)
