r"""Hard frequency-domain constraints on the attitude loop for the structured synthesis.

The loop of :func:`gnc_slosh.synthesis.schedule.attitude_block` broken at the plant input
``delta_tvc`` (the convention of :mod:`gnc_slosh.analysis.loop`) is

.. math:: L(j\omega, \theta) = -A(j\omega)\,e^{-j\omega\tau}\,K(j\omega, \theta)\,P_y(j\omega)

with :math:`P_y` the pitch-plane model from ``delta_tvc`` to ``(theta_imu, theta_dot_imu)``,
:math:`A` the servo, :math:`\tau` the loop delay (exact here, not a Padé approximant) and
:math:`K = C_K(j\omega I - A_K)^{-1}B_K + D_K` the tunable block (``u = K y``).  The
constraints are inequalities :math:`v(\omega_i) \le 0` on a dense frequency grid refined
around the lightly damped poles of every design model:

* **Nichols exclusion region** (EUCASS 2023, Fig. 7): with :math:`g = 20\log_{10}|L|` (dB)
  and :math:`\varphi = \arg(-L) \in (-\pi, \pi]`, the loop is inside the region when
  :math:`-GM_- < g < GM_+` and :math:`|\varphi| < PM`;
  :math:`v = \min\big(\min(GM_+ - g,\ g + GM_-)/GM_s,\ (PM - |\varphi|)/PM_s\big)`
  (scales :math:`GM_s` = 6 dB, :math:`PM_s` = 30 deg).  Outside the region at every
  frequency implies the classical margins :math:`GM_\pm` and :math:`PM` (at a gain
  crossover :math:`g = 0`, at a phase crossover :math:`\varphi = 0`) and is stronger: the
  curve may not cut through the region between two crossovers either;
* **delay margin** :math:`\tau_{dm}` (``NicholsRegion.delay_margin``, designed for, not
  only verified): a second exclusion region near :math:`|L| = 1`, on the lag side, whose
  phase width grows with frequency: :math:`|g| < g_{dm}` (2 dB) and
  :math:`0 \le \varphi < h(\omega)`,
  :math:`h(\omega) = \max\big(PM, \min(\omega\tau_{dm}, \varphi_{cap})\big)`,
  :math:`\varphi_{cap} = 170` deg;
  :math:`v = \min\big((g_{dm} - |g|)/GM_s,\ \min(h - \varphi, \varphi)/PM_s\big)` (continuous:
  0 on both phase edges).  Derivation: a pure delay :math:`\tau` turns :math:`-L` into
  :math:`-L e^{-j\omega\tau}`, which at a gain crossover :math:`\omega_c` reaches the
  critical direction (phase 0) first for :math:`\omega_c\tau = \varphi'_c`, with
  :math:`\varphi' = \varphi` if :math:`\varphi \ge 0` and :math:`\varphi + 2\pi` (:math:`>
  \pi`) if :math:`\varphi < 0`; the delay margin is :math:`\min_c \varphi'_c/\omega_c`.
  Outside both regions at :math:`\omega_c` (:math:`g = 0`) gives :math:`\varphi'_c \ge
  \min(\omega_c\tau_{dm}, \varphi_{cap})`, i.e. a delay margin :math:`\ge \tau_{dm}` at every
  crossover below :math:`\varphi_{cap}/\tau_{dm}` (for :math:`\omega_c\tau_{dm} \le PM` the
  Nichols region already implies it).  Conservatism: the region is imposed over
  :math:`|g| < 2` dB where the delay margin needs :math:`g = 0` only (the margin of the
  frequency grid: a crossover between grid points is inside that band at its neighbours when
  :math:`|L|` changes by less than 2 dB between them, an assumption the design does not check;
  the verification decides), and
  it guarantees nothing for a crossover above :math:`\varphi_{cap}/\tau_{dm}` (there it
  demands :math:`\varphi \ge 170` deg; keep the crossovers below it, e.g. with a crossover
  range);
* **gain stabilisation** of a band: :math:`v = (g - g_{max})/GM_s`;
* **crossover range** :math:`[\omega_{lo}, \omega_{hi}]`: :math:`v = -g/GM_s` below
  :math:`\omega_{lo}` and :math:`v = g/GM_s` above :math:`\omega_{hi}`.

They enter the synthesis as the exact penalty :math:`\mu\max(0, \max_i v_i)` added to the
H-infinity objective (:func:`gnc_slosh.synthesis.hinfstruct`, ``penalty``): for
:math:`\mu` above the constraint's multiplier a local minimiser of the penalised problem
satisfies the constraint (Nocedal & Wright 2006, *Numerical Optimization*, 2nd ed.,
Theorem 17.3); its (sub)gradient is that of the most violated :math:`v_i`, from
:math:`\partial g = \tfrac{20}{\ln 10}\mathrm{Re}(\partial L/L)`,
:math:`\partial\varphi = \mathrm{Im}(\partial L/L)` and

.. math:: \partial K = \partial C_K R B_K + C_K R\,\partial A_K\,R B_K + C_K R\,\partial B_K
          + \partial D_K, \quad R = (j\omega I - A_K)^{-1}.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from .. import conventions as cv
from .._core.pitch.actuator import servo_matrices
from .._core.linalg.freqresp import freqresp
from ..description.servo import Servo, servo_argument
from ..errors import InputError
from .tunable import Block

__all__ = ["NicholsRegion", "LoopConstraints", "design_grid"]

_DB = 20.0 / np.log(10.0)
_GM_SCALE = 6.0                  # dB
_PM_SCALE = np.radians(30.0)     # rad
#: Largest lag-side half-width of the delay-margin region, rad (below pi: module docstring).
_DELAY_PHASE_CAP = np.radians(170.0)
#: Gain band of the delay-margin region around |L| = 1, dB.
_DELAY_GAIN_DB = 2.0


@dataclass(frozen=True)
class NicholsRegion:
    r"""Exclusion region around the critical point: upper and lower gain margin (dB), phase
    margin (deg), EUCASS 2023 Fig. 7 defaults, and the delay margin (s, 0: none) whose lag-side
    half-width :math:`\max(PM, \min(\omega\tau_{dm}, 170^\circ))` grows with frequency
    (module docstring)."""

    gain_margin_upper_db: float = 6.0
    gain_margin_lower_db: float = 6.0
    phase_margin_deg: float = 30.0
    delay_margin: float = 0.0

    def __post_init__(self):
        for k in ("gain_margin_upper_db", "gain_margin_lower_db", "phase_margin_deg",
                  "delay_margin"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v >= 0):
                raise InputError("NicholsRegion", k, v, "must be a finite number >= 0")
        if not self.phase_margin_deg < 180:
            raise InputError("NicholsRegion", "phase_margin_deg", self.phase_margin_deg,
                             "must be below 180 deg")


def design_grid(models: list, *, omega_min: float = 1e-2, omega_max: float = 1e3,
                n_base: int = 300, n_cluster: int = 25) -> np.ndarray:
    """Frequency grid (rad/s, ascending): log-spaced base plus clusters
    :math:`\\omega_d(1 + \\zeta u)`, :math:`|u| \\le 4`, at every lightly damped (\\zeta < 0.3)
    pole of every model in the band (the refinement of harold's ``_get_freq_grid``).

    Parameters
    ----------
    models : list of control.StateSpace
        The design models.
    omega_min, omega_max : float
        Band, rad/s.
    n_base : int
        Points of the log-spaced base grid.
    n_cluster : int
        Points per cluster.

    Returns
    -------
    ndarray, shape (k,)
        Frequencies, rad/s.
    """
    parts = [np.geomspace(omega_min, omega_max, n_base)]
    u = np.linspace(-4.0, 4.0, n_cluster)
    for m in models:
        lam = np.linalg.eigvals(np.asarray(m.A, float))
        wn = np.abs(lam)
        with np.errstate(invalid="ignore", divide="ignore"):
            zeta = -lam.real / wn
        sel = (lam.imag > 0) & (zeta < 0.3) & (wn > omega_min) & (wn < omega_max)
        for w, z in zip(wn[sel], zeta[sel]):
            wd = w * np.sqrt(max(1.0 - z * z, 0.0))
            parts.append(wd * (1.0 + max(z, 1e-4) * u))
            parts.append(wd * (1.0 + np.linspace(-0.3, 0.3, n_cluster)))
    w = np.unique(np.concatenate(parts))
    return w[(w >= omega_min) & (w <= omega_max)]


class LoopConstraints:
    """The constraints of the module docstring over several design models.

    Parameters
    ----------
    models : list of control.StateSpace
        Pitch-plane models (input ``delta_tvc``; outputs ``theta_imu``, ``theta_dot_imu``).
    block : tunable.Block
        The controller structure, ``n_u = 1``, ``n_y = 2``.
    servo : Servo or None
        The servo and the loop delay (:class:`gnc_slosh.description.Servo`; None: ideal, no
        delay); the delay exact here.
    region : NicholsRegion or None
        The Nichols exclusion region (None: no region constraint).
    gain_bands : sequence of (omega_min, omega_max, max_gain_db)
        Gain-stabilised bands, rad/s and dB.
    crossover : (float, float) or None
        Crossover range, rad/s.
    weight : float
        Penalty factor :math:`\\mu`.
    band_models : int, optional
        The gain-stabilised bands and the crossover range hold on the first ``band_models``
        models only (default: all); the Nichols region holds on every model.
    omega : array_like, optional
        Frequency grid, rad/s (default :func:`design_grid` of the models and bands).
    actuator, delay : optional
        Deprecated form of ``servo``: ``(omega, damping_ratio)`` and the delay, s.
    """

    def __init__(self, models: list, block: Block, *, servo: Servo | None = None,
                 region: NicholsRegion | None = NicholsRegion(), gain_bands: tuple = (),
                 crossover: tuple[float, float] | None = None, weight: float = 10.0,
                 band_models: int | None = None, omega: np.ndarray | None = None,
                 actuator: tuple[float | None, float | None] | None = None,
                 delay: float | None = None) -> None:
        servo = servo_argument("LoopConstraints", servo, actuator, delay)
        if not isinstance(block, Block) or block.n_u != 1 or block.n_y != 2:
            raise InputError("LoopConstraints", "block", block, "must be a tunable block "
                             "with 1 output and 2 inputs (attitude_block)")
        if not (np.isfinite(weight) and weight > 0):
            raise InputError("LoopConstraints", "weight", weight, "must be > 0")
        self.block, self.region, self.weight = block, region, float(weight)
        n_b = len(models) if band_models is None else band_models
        if isinstance(n_b, bool) or not isinstance(n_b, (int, np.integer)) \
                or not 0 <= n_b <= len(models):
            raise InputError("LoopConstraints", "band_models", band_models,
                             f"must be an integer in [0, {len(models)}] (the number of models)")
        self._n_band = int(n_b)
        self.gain_bands = tuple((float(a), float(b), float(g)) for a, b, g in gain_bands)
        self._delay_region = bool(region is not None and region.delay_margin > 0)
        self.crossover = crossover
        w = design_grid(models) if omega is None else np.asarray(omega, float).ravel()
        extra = [np.linspace(a, b, 60) for a, b, _ in self.gain_bands]
        self._plants = []
        for m in models:
            j = m.input_labels.index(cv.DELTA_TVC)
            ii = [m.output_labels.index(n) for n in (cv.THETA_IMU, cv.THETA_DOT_IMU)]
            A, B = np.asarray(m.A, float), np.asarray(m.B, float)[:, [j]]
            C, D = np.asarray(m.C, float)[ii], np.asarray(m.D, float)[ii][:, [j]]
            self._plants.append((A, B, C, D))
        self._servo = servo_matrices(*servo.dynamics)
        self._delay = servo.delay
        self._set_grid(np.unique(np.concatenate([w] + extra)))

    def _response(self, omega):
        """-A e^{-s tau} P on ``omega``: the loop without the controller, (n_models, 2, n_w)."""
        P = [freqresp(A, B, C, D, omega)[:, 0, :] for A, B, C, D in self._plants]
        Aa, Ba, Ca, Da = self._servo
        act = freqresp(Aa, Ba, Ca, Da, omega)[0, 0] if Aa.size else \
            np.full(omega.size, Da[0, 0], complex) if Da.size else np.ones(omega.size)
        return -np.array(P) * (act * np.exp(-1j * omega * self._delay))[None, None, :]

    def _set_grid(self, omega):
        self.omega = omega
        self._G = self._response(omega)
        self._masks = self._build_masks()

    def at(self, omega: np.ndarray) -> "LoopConstraints":
        """The same constraints on another frequency grid (a copy; ``self`` is unchanged).

        Parameters
        ----------
        omega : ndarray
            Frequencies, rad/s, ascending.

        Returns
        -------
        LoopConstraints
        """
        out = copy.copy(self)
        out._set_grid(np.asarray(omega, float).ravel())
        return out

    def refine(self, theta: np.ndarray, *, n_base: int = 4000, n_cluster: int = 200) -> int:
        r"""Add to the grid the frequencies where a constraint is violated between grid points.

        The check grid is log-spaced (``n_base`` points over the grid's span) plus, at every
        lightly damped pole of the design models and of the controller, the offsets
        :math:`\omega_d(1 \pm \zeta u)` with :math:`u` log-spaced over
        :math:`[10^{-2}, \min(10^3, 0.5/\zeta)]` (``n_cluster`` per side): the circle of a
        strong resonance reaches the critical point far outside its half-power band (at
        :math:`u` of the order of its peak gain), where a fixed cluster misses it.  Each local
        maximum of the violation on it with :math:`v > 0` is added (an exchange step of
        semi-infinite programming, Hettich & Kortanek 1993, SIAM Review 35(3), Sec. 7).

        Parameters
        ----------
        theta : ndarray
            Block parameters.
        n_base, n_cluster : int
            Sizes of the check grid.

        Returns
        -------
        int
            Number of frequencies added (0: no violation between the grid points).
        """
        Ak = self.block.matrices(np.asarray(theta, float))[0]
        mats = [A for A, _, _, _ in self._plants] + ([Ak] if Ak.size else [])
        lam = np.concatenate([np.linalg.eigvals(A) for A in mats])
        lo, hi = float(self.omega[0]), float(self.omega[-1])
        parts = [np.geomspace(lo, hi, n_base)]
        wn = np.abs(lam)
        with np.errstate(invalid="ignore", divide="ignore"):
            zeta = -lam.real / wn
        for w0, z in zip(wn[(lam.imag > 0) & (zeta < 0.3)], zeta[(lam.imag > 0) & (zeta < 0.3)]):
            z = max(z, 1e-6)
            u = np.geomspace(1e-2, min(1e3, 0.5 / z), n_cluster)
            wd = w0 * np.sqrt(max(1.0 - z * z, 0.0))
            parts.append(wd * (1.0 + z * np.concatenate([-u[::-1], [0.0], u])))
        w = np.unique(np.concatenate(parts))
        w = w[(w >= lo) & (w <= hi)]
        v = self.at(w).pointwise(theta)
        # local maxima (np.roll wraps the two ends round; they are grid points already)
        bad = (v > 0) & (v >= np.roll(v, 1)) & (v >= np.roll(v, -1))
        new = np.setdiff1d(w[bad], self.omega)
        if new.size:
            self._set_grid(np.unique(np.concatenate([self.omega, new])))
        return int(new.size)

    def _build_masks(self):
        w = self.omega
        out = []
        for a, b, g in self.gain_bands:
            out.append(("band", (w >= a) & (w <= b), g))
        if self.crossover is not None:
            lo, hi = self.crossover
            out.append(("above", w < lo, 0.0))
            out.append(("below", w > hi, 0.0))
        return out

    def _K(self, theta, derivative):
        Ak, Bk, Ck, Dk = self.block.matrices(theta)
        nk = Ak.shape[0]
        s = 1j * self.omega
        if nk:
            R = np.linalg.inv(s[:, None, None] * np.eye(nk) - Ak)          # (n_w, nk, nk)
            RB = R @ Bk
            K = Ck @ RB + Dk                                              # (n_w, 1, 2)
        else:
            K = np.broadcast_to(Dk, (s.size,) + Dk.shape).astype(complex)
        if not derivative:
            return K[:, 0, :], None
        dA, dB, dC, dD = self.block.jacobian(theta)
        if nk:
            # dK = dC R B + C R dA R B + C R dB + dD (n_u = 1: C R is a row per frequency);
            # batched matrix products, not a three-operand einsum (which loops naively)
            CR = (Ck @ R)[:, 0, :]                                        # (n_w, nk)
            T = np.matmul(CR[None], dA) + dC[:, 0, None, :]              # (p, n_w, nk)
            dK = (sum(T[..., k, None] * RB[None, :, k, :] for k in range(nk))  # (p, n_w, n_y)
                  + np.matmul(CR[None], dB) + dD[:, None, 0, :])
        else:
            dK = np.broadcast_to(dD[:, None, 0, :], (dD.shape[0], s.size, dD.shape[2]))
        return K[:, 0, :], dK

    def loop(self, theta: np.ndarray, derivative: bool = False) -> tuple:
        """The loop of every model on the grid.

        Parameters
        ----------
        theta : ndarray, shape (n_params,)
            Block parameters.
        derivative : bool
            Also return the derivative.

        Returns
        -------
        L : ndarray, shape (n_models, n_w), complex
        dL : ndarray, shape (n_params, n_models, n_w), complex, or None
            :math:`\\partial L/\\partial\\theta` (with ``derivative``).
        """
        K, dK = self._K(np.asarray(theta, float), derivative)
        G = self._G                                                       # (m, n_y, n_w)
        L = sum(K[None, :, j] * G[:, j] for j in range(G.shape[1]))
        if not derivative:
            return L, None
        return L, sum(dK[:, None, :, j] * G[None, :, j] for j in range(G.shape[1]))

    def _terms(self, L: np.ndarray) -> list:
        r"""The violations on the loop ``L`` (n_models, n_w), by constraint kind.

        Each term is ``(v, c_g, c_phi, cols)``: violations ``v`` of shape (n_rows, n_cols)
        over the first n_rows models and the grid columns ``cols`` (a slice or a mask), and
        their sensitivities to the gain in dB and to the phase,
        :math:`\partial v = c_g\,\partial g + c_\varphi\,\partial\varphi` (the active
        branch of each minimum).
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            g = _DB * np.log(np.abs(L))
            phi = np.angle(-L)
        out = []
        every = slice(None)
        if self.region is not None:
            gu, gl = self.region.gain_margin_upper_db, self.region.gain_margin_lower_db
            pm = np.radians(self.region.phase_margin_deg)
            up, lo = (gu - g) / _GM_SCALE, (g + gl) / _GM_SCALE
            a = np.minimum(up, lo)
            b = (pm - np.abs(phi)) / _PM_SCALE
            on_gain = a <= b
            out.append((np.minimum(a, b),
                        np.where(on_gain, np.where(up <= lo, -1.0, 1.0) / _GM_SCALE, 0.0),
                        np.where(on_gain, 0.0, -np.sign(phi) / _PM_SCALE), every))
            if self._delay_region:
                # the lag-side band [0, h(omega)) near |L| = 1 (module docstring)
                h = self._lag_half_width(pm)[None]
                a2 = (_DELAY_GAIN_DB - np.abs(g)) / _GM_SCALE
                lag, lead = h - phi, phi
                b2 = np.minimum(lag, lead) / _PM_SCALE
                on_gain = a2 <= b2
                out.append((np.minimum(a2, b2),
                            np.where(on_gain, -np.sign(g) / _GM_SCALE, 0.0),
                            np.where(on_gain, 0.0, np.where(lag <= lead, -1.0, 1.0)
                                     / _PM_SCALE), every))
        nb = self._n_band
        for kind, mask, level in self._masks:
            sign = -1.0 if kind == "above" else 1.0
            v = sign * (g[:nb, mask] - level) / _GM_SCALE
            out.append((v, np.full(v.shape, sign / _GM_SCALE), np.zeros(v.shape), mask))
        return out

    def violations(self, theta: np.ndarray, derivative: bool = False) -> tuple:
        """Every normalised violation :math:`v_i` (> 0: violated).

        Parameters
        ----------
        theta, derivative
            As in :meth:`loop` (with ``derivative``, the gradient).

        Returns
        -------
        v : ndarray, shape (n_i,)
        dv : ndarray, shape (n_params, n_i), or None
        """
        L, dL = self.loop(theta, derivative)
        terms = self._terms(L)
        v = np.concatenate([t[0].ravel() for t in terms]) if terms else np.zeros(0)
        v = np.where(np.isnan(v), np.inf, v)
        if not derivative:
            return v, None
        if not terms:
            return v, np.zeros((dL.shape[0], 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            r = dL / L[None]
            dg, dphi = _DB * r.real, r.imag
        ds = [(cg[None] * dg[:, :cg.shape[0], cols] + cp[None] * dphi[:, :cg.shape[0], cols])
              .reshape(dL.shape[0], -1) for _, cg, cp, cols in terms]
        return v, np.concatenate(ds, axis=1)

    def weighted_gradient(self, theta: np.ndarray, weights: np.ndarray) -> np.ndarray:
        r"""The weighted sum of the violations' gradients, :math:`\sum_i w_i \nabla v_i`,
        without forming them.

        Parameters
        ----------
        theta : ndarray
            Block parameters.
        weights : ndarray, shape (n_i,)
            One per violation of :meth:`violations` (0 where a violation is not finite).

        Returns
        -------
        ndarray, shape (n_params,)

        Notes
        -----
        With :math:`\partial v_i = c_{g,i}\,\partial g + c_{\varphi,i}\,\partial\varphi`,
        :math:`g = 20\log_{10}|L|`, :math:`\varphi = \arg(-L)`, so
        :math:`\partial g = (20/\ln 10)\,\mathrm{Re}(\partial L/L)` and
        :math:`\partial\varphi = \mathrm{Im}(\partial L/L)`, and
        :math:`L_m = K P_m`:
        :math:`\sum_i w_i \nabla v_i = \mathrm{Re}\sum_{\omega, j} \partial K_j(\omega)
        \sum_m G_{m j}(\omega)\,W_m(\omega)` with
        :math:`W = (20/\ln 10)\,\bar c_g/L - j\,\bar c_\varphi/L`, the weighted
        sensitivities summed per model and frequency (the reverse mode of the chain rule of
        :meth:`violations`).
        """
        theta = np.asarray(theta, float)
        w = np.asarray(weights, float).ravel()
        K, dK = self._K(theta, True)
        G = self._G
        L = np.asarray(sum(K[None, :, j] * G[:, j] for j in range(G.shape[1])))
        Cg = np.zeros(L.shape)
        Cp = np.zeros(L.shape)
        terms = self._terms(L)
        if sum(t[0].size for t in terms) != w.size:
            raise InputError("LoopConstraints.weighted_gradient", "weights", w.size,
                             f"must have one weight per violation "
                             f"({sum(t[0].size for t in terms)})")
        k = 0
        for v, cg, cp, cols in terms:
            n = v.size
            wt = w[k:k + n].reshape(v.shape)
            k += n
            rows = slice(0, v.shape[0])
            # a zero weight contributes nothing, also where its coefficient is not finite
            # (a NaN loop value at one model and frequency must not poison the others)
            with np.errstate(invalid="ignore"):
                Cg[rows, cols] += np.where(wt != 0, wt * cg, 0.0)
                Cp[rows, cols] += np.where(wt != 0, wt * cp, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            W = np.where(((Cg != 0) | (Cp != 0)) & np.isfinite(L), (_DB * Cg - 1j * Cp) / L,
                         0.0)
        W = np.where(np.isfinite(W), W, 0.0)
        if np.isfinite(G).all():
            H = np.einsum("mjw,mw->jw", G, W)
        else:
            H = np.where(W[:, None, :] != 0, G * W[:, None, :], 0.0).sum(axis=0)
        return np.nan_to_num(np.real(np.einsum("pwj,jw->p", np.nan_to_num(dK), H)))

    def _lag_half_width(self, pm: float) -> np.ndarray:
        r"""Lag-side phase half-width of the region on the grid, rad, shape (n_w,):
        :math:`\max(PM, \min(\omega\tau_{dm}, \varphi_{cap}))`."""
        tau = 0.0 if self.region is None else self.region.delay_margin
        return np.maximum(pm, np.minimum(self.omega * tau, _DELAY_PHASE_CAP))

    def pointwise(self, theta: np.ndarray) -> np.ndarray:
        """Largest normalised violation at each grid frequency (over models and constraints).

        Parameters
        ----------
        theta
            As in :meth:`loop`.

        Returns
        -------
        ndarray, shape (n_w,)
        """
        v, _ = self.violations(theta)
        n_m, n_w = len(self._plants), self.omega.size
        out = np.full(n_w, -np.inf)
        k = 0
        for _ in range((self.region is not None) + self._delay_region):
            out = np.maximum(out, np.max(v[k:k + n_m * n_w].reshape(n_m, n_w), axis=0))
            k += n_m * n_w
        nb = self._n_band
        for _, mask, _ in self._masks:
            n = int(mask.sum())
            if nb and n:
                part = v[k:k + nb * n].reshape(nb, n)
                out[mask] = np.maximum(out[mask], np.max(part, axis=0))
            k += nb * n
        return out

    def worst(self, theta: np.ndarray) -> float:
        """Largest normalised violation.

        Parameters
        ----------
        theta
            As in :meth:`loop` (the result is the largest of :meth:`pointwise`).

        Returns
        -------
        float
            <= 0: every constraint holds on the grid.
        """
        v, _ = self.violations(theta)
        return float(np.max(v)) if v.size else -np.inf

    def _grid_index_of(self, i: int) -> int:
        """The grid index of the frequency of violation ``i`` (the layout of
        :meth:`violations`)."""
        n_m, n_w = len(self._plants), self.omega.size
        k = i
        for _ in range((self.region is not None) + self._delay_region):
            if k < n_m * n_w:
                return k % n_w
            k -= n_m * n_w
        for _, mask, _ in self._masks:
            n = int(mask.sum())
            if k < self._n_band * n:
                return int(np.flatnonzero(mask)[k % n])
            k -= self._n_band * n
        raise IndexError(i)

    def _at_grid_point(self, k: int) -> "LoopConstraints":
        """The constraints on the one-point grid ``omega[k]`` (the response sliced, not
        recomputed)."""
        out = copy.copy(self)
        out.omega = self.omega[k:k + 1]
        out._G = self._G[:, :, k:k + 1]
        out._masks = out._build_masks()
        return out

    def __call__(self, theta):
        """Exact penalty :math:`\\mu\\max(0, \\max_i v_i)` and its gradient.

        The gradient is that of the largest violation, computed at its frequency only (the
        constraints there on a one-point grid: the same violations, their derivatives).
        """
        theta = np.asarray(theta, float)
        v, _ = self.violations(theta)
        if v.size == 0:
            return 0.0, np.zeros(self.block.n_params)
        i = int(np.argmax(v))
        if not v[i] > 0:
            return 0.0, np.zeros(self.block.n_params)
        if not np.isfinite(v[i]):
            return np.inf, None
        v1, dv1 = self._at_grid_point(self._grid_index_of(i)).violations(theta,
                                                                          derivative=True)
        j = int(np.argmax(v1))
        return self.weight * float(v[i]), self.weight * np.real(dv1[:, j])
