r"""Compiled per-loop scan of SISO loop frequency responses (numba).

The margin engine (:mod:`gnc_slosh._core.margins`) needs, for every loop of a stack, a
frequency grid refined until the loop is resolved between samples, every gain and phase
crossing on it refined to machine precision, the winding of :math:`1 + L` and the peak of
:math:`|1/(1+L) + c|`.  The refinement is adaptive (each loop needs a different number of
samples), which vectorised numpy can only do on flat work lists at the price of many
temporaries; here each loop is scanned by a compiled depth-first bisection, loops run in
parallel (``prange``), and nothing is stored that the caller does not ask for.

Loop representation (:class:`LoopData`): a product of ``nf`` SISO factors, each in modal
form :math:`G_f(s) = d_f + \sum_i r_{fi}/(s - \lambda_{fi})` (the factors' poles side by
side), or, for a factor whose eigenvector matrix is ill conditioned, in complex Schur form
(back substitution in :math:`(sI - T_f)x = Q_f^H b_f`).  Then

.. math:: L(j\omega) = e^{-j\omega\tau}\prod_f G_f(j\omega), \qquad
          \frac{dL}{d\omega} \text{ by the product rule}.

The modal sum of a factor is evaluated as a sum of real second-order terms (a conjugate
pair, or two real poles, per term; :func:`second_order_terms`): one division per pole pair,
vectorised.  No transfer-function polynomial is formed anywhere (each term is the partial
fraction of one pole pair, not a coefficient expansion of the loop).
"""

from __future__ import annotations

import contextlib
import math
import warnings
from typing import NamedTuple

import numba
import numpy as np
from numba.core import types
from numba.extending import overload

__all__ = ["LoopData", "loop_data", "eval_flat", "scan"]

#: Phase change (rad) and log-magnitude change allowed between adjacent grid samples.
MAX_DPHASE = 0.6
MAX_DLOGMAG = 0.6
#: Below this |L| the refinement criterion is not enforced (gain margin > 60 dB).
MAG_FLOOR = 1e-3
MAG_CEIL = 1e8               # above this |L| the response is not resolved further
MAX_DEPTH = 45               # bisections of one initial interval
MAX_SAMPLES = 8000           # refinement samples per loop
NEWTON_ITERS = 30
ROOT_TOL = 1e-7              # residual for a refined crossing to be kept
GOLDEN_ITERS = 28
PEAK_ITERS = 60             # Illinois iterations on the disk-function slope
PEAKS = 4                    # local maxima of the disk function refined per loop
_STACK = 2 * MAX_DEPTH + 4


class LoopData(NamedTuple):
    r"""Stack of ``N`` SISO loops as products of ``nf`` factors (kernel container).

    Attributes
    ----------
    pz : ndarray, shape (N, 4, nt)
        The modal sums of all factors as real second-order terms
        (:func:`second_order_terms`), side by side (factor ``f`` in columns
        ``fstart[f]:fstart[f + 1]``), rows :math:`n_0, n_1, c_0, c_1` (contiguous real rows:
        the inner sum runs vectorised on unit-stride data).
    fstart : ndarray of int, shape (nf + 1,)
        Column offsets of the factors' terms.
    d : ndarray, shape (N, nf)
        Feedthrough of each factor.
    fmap : ndarray of int, shape (N, nf)
        -1 for a factor in modal form, otherwise its row in ``ft, fb, fc``.
    ft, fb, fc : ndarray, shapes (M, nm, nm), (M, nm), (M, nm), complex
        Complex Schur form :math:`T = Q^H A Q` (upper triangular, padded with -1 on the
        diagonal), :math:`Q^H b` and :math:`c Q` of the factors whose eigenvector matrix is
        ill conditioned.
    tau : ndarray, shape (N,)
        Pure delays, s.
    """

    pz: np.ndarray
    fstart: np.ndarray
    d: np.ndarray
    fmap: np.ndarray
    ft: np.ndarray
    fb: np.ndarray
    fc: np.ndarray
    tau: np.ndarray

    @property
    def schur(self):
        """Loops with at least one factor in Schur form (the others are compiled without the
        Schur path), bool (N,)."""
        return (self.fmap >= 0).any(axis=1)

    def take(self, rows):
        """Sub-stack of the loops ``rows`` (the Schur data is shared)."""
        return self._replace(pz=self.pz[rows], d=self.d[rows], fmap=self.fmap[rows],
                             tau=self.tau[rows])


def second_order_terms(poles, res):
    r"""Modal sum as a sum of real second-order terms :math:`(n_1 s + n_0)/(s^2 + c_1 s + c_0)`.

    Parameters
    ----------
    poles, res : ndarray, shape (N, n), complex
        Poles (closed under conjugation, as LAPACK returns them for a real matrix) and
        residues of ``N`` SISO systems.

    Returns
    -------
    ndarray, shape (N, 4, nt)
        Rows :math:`n_0, n_1, c_0, c_1` of the terms, ``nt = ceil(n / 2)`` (the count for
        finite poles closed under conjugation); a row with non-finite poles is padded with
        the zero term :math:`0/(s^2 + s + 1)`.

    Notes
    -----
    A conjugate pair :math:`\lambda, \bar\lambda` with residues :math:`r, \bar r` gives
    :math:`n_1 = 2\,\mathrm{Re}\,r`, :math:`n_0 = -2\,\mathrm{Re}(r\bar\lambda)`,
    :math:`c_1 = -2\,\mathrm{Re}\,\lambda`, :math:`c_0 = |\lambda|^2`; two real poles
    :math:`p, q` with residues :math:`r, u` give :math:`n_1 = r + u`,
    :math:`n_0 = -(r q + u p)`, :math:`c_1 = -(p + q)`, :math:`c_0 = p q`; an odd real pole
    is paired with :math:`q = -\max(1, |p|)`, :math:`u = 0` (a cancelled pole-zero pair
    off the imaginary axis).  The residue of :math:`\bar\lambda` is taken as the conjugate
    of that of :math:`\lambda` (and real poles' residues as real), so that every term is real.
    Half as many divisions per frequency as the first-order sum, and no conjugate
    rounding asymmetry.  Conditioning at :math:`s = j\omega` is that of the factored form:
    :math:`c_0 - \omega^2` cancels only where :math:`|c_1\omega|` carries the value.
    """
    P = np.ascontiguousarray(poles, complex)
    R = np.ascontiguousarray(res, complex)
    N, n = P.shape
    if n == 0 or N == 0:
        return np.zeros((N, 4, 0))
    out = np.empty((N, 4, (n + 1) // 2))      # pairs + ceil(reals / 2) <= ceil(n / 2)
    _terms(P, R, out)
    return out


@numba.njit(inline="always", cache=True, error_model="numpy")
def _put(out, k, j, n0, n1, c0, c1):
    out[k, 0, j], out[k, 1, j], out[k, 2, j], out[k, 3, j] = n0, n1, c0, c1


@numba.njit(parallel=True, cache=True, error_model="numpy")
def _terms(P, R, out):
    """Fill :func:`second_order_terms` (pairs, then real poles two by two, in order)."""
    N, n = P.shape
    nt = out.shape[2]
    for k in numba.prange(N):
        j = 0
        for i in range(n):
            lam = P[k, i]
            if lam.imag > 0:
                r = R[k, i]
                _put(out, k, j, -2.0 * (r * lam.conjugate()).real, 2.0 * r.real,
                     abs(lam) ** 2, -2.0 * lam.real)
                j += 1
        have = False
        p, r = 0.0, 0.0
        for i in range(n):
            if P[k, i].imag == 0:
                if not have:
                    p, r = P[k, i].real, R[k, i].real
                    have = True
                else:
                    q, u = P[k, i].real, R[k, i].real
                    _put(out, k, j, -(r * q + u * p), r + u, p * q, -(p + q))
                    j += 1
                    have = False
        if have:
            q = -max(1.0, abs(p))
            _put(out, k, j, -(r * q), r, p * q, -(p + q))
            j += 1
        while j < nt:
            _put(out, k, j, 0.0, 0.0, 1.0, 1.0)
            j += 1


def loop_data(factors, tau) -> LoopData:
    """Assemble :class:`LoopData` from a list of single-input single-output ``ModalData``.

    Parameters
    ----------
    factors : sequence of gnc_slosh._core.freqresp.ModalData
        Factors of equal stack length ``N`` (the loop is their product).
    tau : ndarray, shape (N,)
        Pure delays, s.

    Notes
    -----
    Factors whose eigenvector matrix is too ill conditioned for the modal sum (e.g. a
    rigid-body double integrator, a defective eigenvalue) are kept in complex Schur form
    (``scipy.linalg.schur``, one call per such factor; they are rare) and evaluated by
    triangular back substitution, :math:`O(n^2)` per frequency.
    """
    import scipy.linalg
    N = factors[0].A.shape[0]
    nf = len(factors)
    nm = max(1, max(f.n for f in factors))
    bad = [(j, np.flatnonzero(~f.modal_ok)) for j, f in enumerate(factors)]
    M = sum(b.size for _, b in bad)
    ft = np.zeros((max(M, 1), nm, nm), complex)
    fb = np.zeros((max(M, 1), nm), complex)
    fc = np.zeros((max(M, 1), nm), complex)
    d = np.empty((N, nf))
    fmap = np.full((N, nf), -1, np.int64)
    terms = []
    row = 0
    for j, f in enumerate(factors):
        n = f.n
        d[:, j] = f.D[:, 0, 0]
        r = f.residues.copy()
        for k in bad[j][1]:
            T, Q = scipy.linalg.schur(f.A[k], output="complex")
            ft[row] = -np.eye(nm)
            ft[row, :n, :n] = T
            fb[row, :n] = Q.conj().T @ f.B[k, :, 0]
            fc[row, :n] = f.C[k, 0, :] @ Q
            fmap[k, j] = row
            r[k] = 0.0                   # evaluated in Schur form
            row += 1
        terms.append(second_order_terms(f.poles, r))
    fstart = np.concatenate([[0], np.cumsum([t.shape[-1] for t in terms])]).astype(np.int64)
    pz = np.ascontiguousarray(np.concatenate(terms, axis=-1)) if terms else np.zeros((N, 4, 0))
    return LoopData(pz, fstart, d, fmap, ft, fb, fc,
                    np.ascontiguousarray(np.broadcast_to(np.asarray(tau, float), (N,))))


#: Compiled with reassociation and contraction allowed (vectorised sums, fused
#: multiply-adds) but IEEE infinities, NaN and signed zeros kept (the scan relies on them).
_jit = dict(cache=True, error_model="numpy", fastmath={"reassoc", "contract", "arcp"})


@numba.njit(inline="always", **_jit)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return math.nan


@numba.njit(**_jit)
def _schur(ft, fb, fc, m, dk, w, ws):
    """G(jw), dG/dw of a factor in Schur form: back substitution in (jwI - T) x = Q^H b
    (``ws``: workspace of shape (2, nm))."""
    nm = ft.shape[1]
    s = 1j * w
    x = ws[0]
    x2 = ws[1]
    for i in range(nm - 1, -1, -1):
        acc = fb[m, i]
        acc2 = 0j
        for j in range(i + 1, nm):
            acc += ft[m, i, j] * x[j]
        x[i] = acc / (s - ft[m, i, i])
    for i in range(nm - 1, -1, -1):
        acc2 = x[i]
        for j in range(i + 1, nm):
            acc2 += ft[m, i, j] * x2[j]
        x2[i] = acc2 / (s - ft[m, i, i])
    G = dk + 0j
    dG = 0j
    for i in range(nm):
        G += fc[m, i] * x[i]
        dG += fc[m, i] * x2[i]
    return G, -1j * dG


@numba.njit(inline="always", **_jit)
def _modal(Z, dk, lo, hi, w):
    """G_f(jw) and dG_f/dw of a factor in modal form, summed over its second-order terms
    G_t = N/D, N = n0 + j n1 w, D = c0 - w^2 + j c1 w (``Z`` the (4, nt) rows of
    :attr:`LoopData.pz`, :func:`second_order_terms`); dG_t/dw = (j n1 - G_t dD/dw)/D,
    dD/dw = -2w + j c1.  Real arithmetic, one division per term."""
    gr, gi, hr, hi_ = dk, 0.0, 0.0, 0.0
    w2 = w * w
    for i in range(lo, hi):
        n0, n1, c0, c1 = Z[0, i], Z[1, i], Z[2, i], Z[3, i]
        dr = c0 - w2
        di = c1 * w
        inv = 1.0 / (dr * dr + di * di)
        ni = n1 * w
        tr = (n0 * dr + ni * di) * inv
        ti = (ni * dr - n0 * di) * inv
        er = 2.0 * w * tr + ti * c1            # j n1 - G dD/dw
        ei = n1 - tr * c1 + 2.0 * w * ti
        gr += tr
        gi += ti
        hr += (er * dr + ei * di) * inv
        hi_ += (ei * dr - er * di) * inv
    return complex(gr, gi), complex(hr, hi_)


@numba.njit(inline="always", **_jit)
def _delayed(L, dL, t, w):
    """L e^{-jwt} and its omega-derivative."""
    if t == 0.0:
        return L, dL
    ph = complex(math.cos(w * t), -math.sin(w * t))
    return L * ph, (dL - 1j * t * L) * ph


def _eval_modal(Z, fs, dk, mk, sch, ws, t, w):
    """L(jw) and dL/dw (delay included) of a loop whose factors are all in modal form; the
    factors multiply (product rule for the derivative)."""
    nf = fs.size - 1
    L, dL = _modal(Z, dk[0], fs[0], fs[1], w)
    for f in range(1, nf):
        G, dG = _modal(Z, dk[f], fs[f], fs[f + 1], w)
        dL = dL * G + L * dG
        L = L * G
    return _delayed(L, dL, t, w)


def _eval_mixed(Z, fs, dk, mk, sch, ws, t, w):
    """As :func:`_eval_modal`, the factors with ``mk >= 0`` in Schur form ``sch = (ft, fb,
    fc)`` (back substitution, workspace ``ws``)."""
    nf = fs.size - 1
    L, dL = 1.0 + 0j, 0.0 + 0j
    for f in range(nf):
        if mk[f] >= 0:
            G, dG = _schur(sch[0], sch[1], sch[2], mk[f], dk[f], w, ws)
        else:
            G, dG = _modal(Z, dk[f], fs[f], fs[f + 1], w)
        dL = dL * G + L * dG
        L = L * G
    return _delayed(L, dL, t, w)


@contextlib.contextmanager
def _quiet_compile():
    """Silence numba's internal ``NumbaIRAssumptionWarning`` (a pedantic SSA check that
    fires when the overload below is inlined; the compiled code is verified against the
    non-inlined build: identical crossings) during a first, uncached compile."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.core.errors.NumbaIRAssumptionWarning)
        yield


def _evaluate(Z, fs, dk, mk, sch, ws, t, w):
    """L(jw), dL/dw of one loop (compiled: :func:`_eval_modal` when ``sch`` is None,
    :func:`_eval_mixed` otherwise)."""
    if sch is None:
        return _eval_modal(Z, fs, dk, mk, sch, ws, t, w)
    return _eval_mixed(Z, fs, dk, mk, sch, ws, t, w)


@overload(_evaluate, inline="always", jit_options=_jit)
def _evaluate_typed(Z, fs, dk, mk, sch, ws, t, w):
    # chosen by the type of ``sch`` at compile time: the Schur path's mere presence, even
    # untaken, makes the modal sum ~2x slower (the arrays it passes must live in memory)
    return _eval_modal if isinstance(sch, types.NoneType) else _eval_mixed


@numba.njit(inline="always", **_jit)
def _ev(E, w):
    """L(jw), dL/dw of one loop, ``E = (Z, fstart, d, fmap, sch, workspace, tau)`` its slice
    of :class:`LoopData` (:func:`_slice`)."""
    return _evaluate(E[0], E[1], E[2], E[3], E[4], E[5], E[6], w)


@numba.njit(**_jit)
def _ev_cold(E, w):
    """:func:`_ev` compiled once (not inlined) for the seldom-called refinements: every
    inlined copy of the evaluator lengthens numba's first compile."""
    return _ev(E, w)


@numba.njit(inline="always", **_jit)
def _slice(pz, fstart, d, fmap, sch, tau, k, ws):
    """The evaluation tuple of loop ``k`` (``sch``: None, or (ft, fb, fc))."""
    return (pz[k], fstart, d[k], fmap[k], sch, ws, tau[k])


@numba.njit(parallel=True, **_jit)
def _eval_flat(pz, fstart, d, fmap, sch, tau, idx, omega, out, dout):
    nm = 1 if sch is None else sch[0].shape[1]
    for j in numba.prange(idx.size):
        ws = np.empty((2, nm), np.complex128)
        out[j], dout[j] = _ev(_slice(pz, fstart, d, fmap, sch, tau, idx[j], ws), omega[j])


def eval_flat(ld: LoopData, idx, omega, derivative: bool = False):
    """Loop responses at per-sample frequencies (flat layout; delay included)."""
    idx = np.ascontiguousarray(idx, np.int64)
    omega = np.ascontiguousarray(omega, float)
    out = np.empty(idx.size, complex)
    dout = np.empty(idx.size, complex)
    schur = ld.schur[idx]
    for sel, sch in ((~schur, None), (schur, (ld.ft, ld.fb, ld.fc))):
        if sel.any():
            o = np.empty(int(sel.sum()), complex)
            do = np.empty_like(o)
            with _quiet_compile():
                _eval_flat(ld.pz, ld.fstart, ld.d, ld.fmap, sch, ld.tau, idx[sel],
                           omega[sel], o, do)
            out[sel], dout[sel] = o, do
    return (out, dout) if derivative else out


@numba.njit(inline="always", **_jit)
def _hidden(fa, fb, da, db, hx):
    """Cubic-Hermite test for a pair of roots hidden between two samples of equal sign."""
    sa = _sign(fa)
    if not (sa == _sign(fb)):
        return False
    if not (sa * da < 0.0 and sa * db > 0.0):
        return False
    lo = math.inf
    for tt in (0.25, 0.5, 0.75):
        h00 = 2 * tt**3 - 3 * tt**2 + 1
        h10 = tt**3 - 2 * tt**2 + tt
        h01 = -2 * tt**3 + 3 * tt**2
        h11 = tt**3 - tt**2
        p = h00 * fa + h10 * hx * da + h01 * fb + h11 * hx * db
        lo = min(lo, sa * p)
    return lo < 0.5 * min(abs(fa), abs(fb))


@numba.njit(inline="always", **_jit)
def _angle(z):
    return math.atan2(z.imag, z.real)


@numba.njit(inline="always", **_jit)
def _div(a, b):
    """a / b for complex numbers, NaN (not an exception) when b == 0."""
    if b == 0:
        return complex(math.nan, math.nan)
    return a / b


@numba.njit(inline="always", **_jit)
def _log(x):
    """ln x for x >= 0 (-inf at 0, NaN for NaN), without raising."""
    if x > 0.0:
        return math.log(x)
    if x == 0.0:
        return -math.inf
    return math.nan


_FLOOR2 = MAG_FLOOR ** 2
_CEIL2 = MAG_CEIL ** 2
_COS2_DPHASE = math.cos(MAX_DPHASE) ** 2
_EXP_DLOGMAG = math.exp(2.0 * MAX_DLOGMAG)
#: Sample record layout (float64[7]): w, ln w, Re L, Im L, |L|^2, Re(dL conj L),
#: Im(dL conj L).  No transcendental per sample: the resolution tests compare angles by
#: dot products and magnitudes by ratios; ln|L| and arg(-L) are computed only where a
#: crossing or a hidden-pair test needs their values.
_REC = 7


@numba.njit(inline="always", **_jit)
def _wrap(x):
    """Angle difference wrapped to [-pi, pi]."""
    return x - 2.0 * math.pi * math.floor(x / (2.0 * math.pi) + 0.5)


@numba.njit(inline="always", **_jit)
def _record(E, w, lw, buf, i):
    """Evaluate the loop at ``w`` (``lw = ln w``) and fill the sample record ``buf[i]``
    (indices, not views: array views cost reference counting in the inner loop)."""
    L, dL = _ev(E, w)
    buf[i, 0] = w
    buf[i, 1] = lw
    buf[i, 2], buf[i, 3] = L.real, L.imag
    buf[i, 4] = L.real * L.real + L.imag * L.imag
    buf[i, 5] = dL.real * L.real + dL.imag * L.imag
    buf[i, 6] = dL.imag * L.real - dL.real * L.imag


@numba.njit(inline="always", **_jit)
def _copy(src, i, dst, j):
    for c in range(_REC):
        dst[j, c] = src[i, c]


@numba.njit(inline="always", **_jit)
def _lnabs(S, i):
    """ln|L| of record ``i`` (-inf at 0)."""
    m2 = S[i, 4]
    if 1e-300 < m2 < 1e300:
        return 0.5 * math.log(m2)
    return _log(math.hypot(S[i, 2], S[i, 3]))


@numba.njit(inline="always", **_jit)
def _argm(S, i):
    """arg(-L) of record ``i``, in (-pi, pi]."""
    return math.atan2(-S[i, 3], -S[i, 2])


@numba.njit(inline="always", **_jit)
def _gsign(S, i):
    """sign(ln|L|) without the logarithm."""
    return _sign(S[i, 4] - 1.0)


@numba.njit(inline="always", **_jit)
def _psign(S, i):
    """sign(arg(-L)) without atan2, except on the real axis (signed zeros as atan2)."""
    y = -S[i, 3]
    if y > 0.0:
        return 1.0
    if y < 0.0:
        return -1.0
    if math.isnan(y) or math.isnan(S[i, 2]):
        return math.nan
    return _sign(math.atan2(y, -S[i, 2]))


@numba.njit(inline="always", **_jit)
def _turns(ar, ai, br, bi):
    """True when the angle between a and b exceeds MAX_DPHASE (False when one is 0)."""
    dot = ar * br + ai * bi
    if dot <= 0.0:
        return dot < 0.0 or (ar * ar + ai * ai) * (br * br + bi * bi) > 0.0
    return dot * dot < _COS2_DPHASE * ((ar * ar + ai * ai) * (br * br + bi * bi))


@numba.njit(inline="always", **_jit)
def _needs_split(S, ia, ib):
    r"""True when the interval between sample records ``A`` and ``B`` must be bisected.

    Bisect while the phase of :math:`L` or of :math:`1 + L` turns by more than
    ``MAX_DPHASE`` or :math:`\ln|L|` changes by more than ``MAX_DLOGMAG`` (while
    :math:`|L| >` ``MAG_FLOOR``), or a cubic-Hermite interpolant (exact derivatives) of
    :math:`\ln|L|` or :math:`\arg(-L)` hides a pair of crossings; never above
    :math:`|L| =` ``MAG_CEIL`` at both ends or below a relative width of :math:`10^{-12}`.
    """
    wa, wb = S[ia, 0], S[ib, 0]
    if not (wb > wa * (1 + 1e-12) + 1e-300):
        return False
    ma, mb = S[ia, 4], S[ib, 4]
    if not (min(ma, mb) < _CEIL2):
        return False
    big = max(ma, mb) > _FLOOR2
    ar, ai, br, bi = S[ia, 2], S[ia, 3], S[ib, 2], S[ib, 3]
    if big and (_turns(ar, ai, br, bi) or mb > _EXP_DLOGMAG * ma or ma > _EXP_DLOGMAG * mb):
        return True
    if _turns(1.0 + ar, ai, 1.0 + br, bi):
        return True
    if big and not (math.isfinite(ar) and math.isfinite(ai) and math.isfinite(br)
                    and math.isfinite(bi)):
        return True
    hx = S[ib, 1] - S[ia, 1]
    if not math.isfinite(hx):
        return False
    # hidden pairs need the slope to change sign inside: only then the values are computed
    if S[ia, 5] * S[ib, 5] < 0.0 and _gsign(S, ia) == _gsign(S, ib):
        if _hidden(_lnabs(S, ia), _lnabs(S, ib), wa * S[ia, 5] / ma, wb * S[ib, 5] / mb, hx):
            return True
    if big and S[ia, 6] * S[ib, 6] < 0.0:
        ha = _argm(S, ia)
        rot = math.atan2(ar * bi - ai * br, ar * br + ai * bi)
        return _hidden(ha, ha + rot, wa * S[ia, 6] / ma, wb * S[ib, 6] / mb, hx)
    return False


@numba.njit(**_jit)
def _fun(E, w, kind):
    """ln|L| (kind 0) or arg(-L) (kind 1) and its omega-derivative."""
    L, dL = _ev(E, w)
    q = _div(dL, L)
    if kind == 0:
        return _log(abs(L)), q.real
    return _angle(-L), q.imag


@numba.njit(**_jit)
def _newton(E, a, b, ya, yb, kind):
    r"""Safeguarded Newton on a bracket with a sign change; best iterate and its residual.

    Stops when the Newton step falls below ``1e-14`` of the iterate (rounding level of
    :math:`\ln|L|` and :math:`\arg L`: smaller steps only wander inside the noise, and would
    fall outside the bracket and trigger needless bisections).
    """
    x = a if abs(ya) < abs(yb) else b
    fx, dfx = _fun(E, x, kind)
    xbest, fbest = x, fx
    for _ in range(NEWTON_ITERS):
        step = fx / dfx
        if fx == 0.0 or abs(step) <= 1e-14 * abs(x) or b - a <= 4e-16 * b:
            break
        xn = x - step
        if not math.isfinite(xn) or xn <= a or xn >= b:
            xn = 0.5 * (a + b)
        fn, dfn = _fun(E, xn, kind)
        if _sign(fn) == _sign(ya):
            a, ya = xn, fn
        else:
            b, yb = xn, fn
        if abs(fn) < abs(fbest):
            xbest, fbest = xn, fn
        x, fx, dfx = xn, fn, dfn
    return xbest, fbest


@numba.njit(inline="always", **_jit)
def _disk_value2(L, c):
    """|1/(1+L) + c|^2 = |1 + c(1+L)|^2/|1+L|^2 (no square root; inf where 1 + L = 0)."""
    fr, fi = 1.0 + L.real, L.imag
    nr, ni = 1.0 + c * fr, c * fi
    v = (nr * nr + ni * ni) / (fr * fr + fi * fi)
    return math.inf if math.isnan(v) else v


@numba.njit(inline="always", **_jit)
def _disk_slope(E, w, c):
    """|1/(1+L) + c|^2 at ``w`` and a positive multiple of its omega-derivative:
    with F = 1 + L, N = 1 + cF, v = |N|^2/|F|^2 and dv/dw |F|^4 / 2 =
    c Re(conj(N) dL)|F|^2 - |N|^2 Re(conj(F) dL)."""
    L, dL = _ev_cold(E, w)
    fr, fi = 1.0 + L.real, L.imag
    nr, ni = 1.0 + c * fr, c * fi
    f2 = fr * fr + fi * fi
    n2 = nr * nr + ni * ni
    slope = c * (nr * dL.real + ni * dL.imag) * f2 - n2 * (fr * dL.real + fi * dL.imag)
    v = n2 / f2
    return (math.inf if math.isnan(v) else v), slope


@numba.njit(**_jit)
def _peak(E, a, wq, b, c):
    """Maximum of |1/(1+L) + c|^2 near the grid maximum ``wq`` (neighbours ``a < wq < b``):
    the root of its slope by the Illinois method (regula falsi with halving) on the bracket
    that the slope at ``wq`` points to, to a relative width of 1e-10; golden section on
    [a, b] where the slopes do not bracket a maximum.  (max, argmax) of the points
    evaluated."""
    vq, sq = _disk_slope(E, wq, c)
    vbest, xbest = vq, wq
    if sq > 0:
        lo, slo = wq, sq
        hi = b
        vhi, shi = _disk_slope(E, hi, c)
        if vhi > vbest:
            vbest, xbest = vhi, hi
    elif sq < 0:
        hi, shi = wq, sq
        lo = a
        vlo, slo = _disk_slope(E, lo, c)
        if vlo > vbest:
            vbest, xbest = vlo, lo
    else:
        return vbest, xbest
    if not (slo > 0 and shi < 0 and hi > lo):
        vg, xg = _golden(E, a, b, c)
        return (vg, xg) if vg > vbest else (vbest, xbest)
    side = 0
    for _ in range(PEAK_ITERS):
        x = hi - shi * (hi - lo) / (shi - slo)
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        vx, sx = _disk_slope(E, x, c)
        if vx > vbest:
            vbest, xbest = vx, x
        if sx > 0:
            lo, slo = x, sx
            if side == 1:
                shi *= 0.5
            side = 1
        elif sx < 0:
            hi, shi = x, sx
            if side == -1:
                slo *= 0.5
            side = -1
        else:
            break
        if hi - lo <= 1e-10 * hi:
            break
    return vbest, xbest


@numba.njit(**_jit)
def _golden(E, a, b, c):
    """Golden-section maximisation of |1/(1+L) + c|^2 on [a, b]; (max, argmax)."""
    gr = 0.5 * (math.sqrt(5.0) - 1)
    x1 = b - gr * (b - a)
    x2 = a + gr * (b - a)
    f1 = _disk_value2(_ev_cold(E, x1)[0], c)
    f2 = _disk_value2(_ev_cold(E, x2)[0], c)
    for _ in range(GOLDEN_ITERS):
        if f1 > f2:
            b = x2
            x2, f2 = x1, f1
            x1 = b - gr * (b - a)
            f1 = _disk_value2(_ev_cold(E, x1)[0], c)
        else:
            a = x1
            x1, f1 = x2, f2
            x2 = a + gr * (b - a)
            f2 = _disk_value2(_ev_cold(E, x2)[0], c)
    return (f1, x1) if f1 > f2 else (f2, x2)


@numba.njit(inline="always", **_jit)
def _keep_peak(pk, v, w, a, b):
    """Insert the local maximum (v at w, bracket [a, b]) into the sorted top list ``pk``."""
    n = pk.shape[0]
    if not (v > pk[n - 1, 0]):
        return
    i = n - 1
    while i > 0 and pk[i - 1, 0] < v:
        for c in range(4):
            pk[i, c] = pk[i - 1, c]
        i -= 1
    pk[i, 0], pk[i, 1], pk[i, 2], pk[i, 3] = v, w, a, b


@numba.njit(**_jit)
def _crossing(E, S, ia, ib, kind, ws, Ls, k, n):
    """Refine a sign change of ln|L| (kind 0) or arg(-L) (kind 1) between records ``S[ia]``
    and ``S[ib]`` and store it in row ``k`` of ``ws``/``Ls`` (count ``n``); new count."""
    if kind == 0:
        ya, yb = _lnabs(S, ia), _lnabs(S, ib)
    else:
        ya, yb = _argm(S, ia), _argm(S, ib)
    if not (math.isfinite(ya) and math.isfinite(yb)) or _sign(ya) == _sign(yb):
        return n
    if kind == 1 and not (abs(yb - ya) < math.pi and S[ia, 4] > 0.0 and S[ib, 4] > 0.0):
        return n
    # an asymptote at the crossing level (e.g. |L| -> 1 as w -> inf for L = (s+2)/(s+1)): both
    # ends at rounding level and a flat log-slope -- a sign change of noise, not a crossing
    if max(abs(ya), abs(yb)) < 1e-9 and max(abs(S[ia, 0] * S[ia, 5 + kind] / S[ia, 4]),
                                            abs(S[ib, 0] * S[ib, 5 + kind] / S[ib, 4])) < 1e-6:
        return n
    x, fx = _newton(E, S[ia, 0], S[ib, 0], ya, yb, kind)
    if not (math.isfinite(fx) and abs(fx) < ROOT_TOL):
        return n
    maxc = ws.shape[1]
    if n > 0 and abs(x - ws[k, min(n, maxc) - 1]) <= 1e-10 * x:
        return n
    if n < maxc:
        ws[k, n] = x
        Ls[k, n] = _ev_cold(E, x)[0]
    return n + 1


@numba.njit(inline="always", **_jit)
def _fwrap(S, ia, ib):
    """Multiple of 2 pi that the principal-value difference arg(1+L_b) - arg(1+L_a) misses
    when 1 + L crosses the negative real axis between the samples (only evaluated where
    Im(1 + L) changes sign, signed zeros as atan2); NaN for a non-finite sample."""
    ar, ai, br, bi = 1.0 + S[ia, 2], S[ia, 3], 1.0 + S[ib, 2], S[ib, 3]
    if not (math.isfinite(ar) and math.isfinite(ai) and math.isfinite(br)
            and math.isfinite(bi)) or (ar == 0 and ai == 0) or (br == 0 and bi == 0):
        return math.nan                 # arg(1 + L) undefined: the count falls back
    if (math.copysign(1.0, ai) > 0) == (math.copysign(1.0, bi) > 0):
        return 0.0
    raw = math.atan2(bi, br) - math.atan2(ai, ar)
    return _wrap(raw) - raw


@numba.njit(parallel=True, **_jit)
def _scan(pz, fstart, d, fmap, sch, tau, rows, start, grid, cdisk, keep, gc_w, gc_L, gc_n,
          pc_w, pc_L, pc_n, wind, ends, disk, disk_w, n_samp, n_unres, resp_w, resp_L):
    # the loop body is a separate (serial) function: numba's parallel-loop passes on the body
    # with everything inlined made the first compile 70 s instead of 19 s
    for kk in numba.prange(rows.size):
        _scan_loop(pz, fstart, d, fmap, sch, tau, rows[kk], start, grid, cdisk, keep, gc_w,
                   gc_L, gc_n, pc_w, pc_L, pc_n, wind, ends, disk, disk_w, n_samp, n_unres,
                   resp_w, resp_L)
    return 0


@numba.njit(**_jit)
def _scan_loop(pz, fstart, d, fmap, sch, tau, k, start, grid, cdisk, keep, gc_w, gc_L, gc_n,
               pc_w, pc_L, pc_n, wind, ends, disk, disk_w, n_samp, n_unres, resp_w, resp_L):
    """Scan of loop ``k`` (see :func:`scan`)."""
    nc = cdisk.size
    nm = 1 if sch is None else sch[0].shape[1]
    E = _slice(pz, fstart, d, fmap, sch, tau, k, np.empty((2, nm), np.complex128))
    i0, i1 = start[k], start[k + 1]
    ng = i1 - i0
    if ng == 0:
        return
    rec = np.empty((ng, _REC))
    for j in range(ng):
        _record(E, grid[i0 + j], _log(grid[i0 + j]), rec, j)
    # depth-first bisection stack: entry t = records 2t (left end), 2t + 1 (right end)
    st = np.empty((2 * _STACK, _REC))
    dep = np.empty(_STACK, np.int64)
    budget = MAX_SAMPLES
    unres = 0
    ngc, npc = 0, 0
    W = 0.0
    # disk peaks: the PEAKS highest local maxima of |1/(1+L) + c|^2 on the grid, as
    # (value, sample, left neighbour, right neighbour); the last two samples' values
    pk = np.full((nc, PEAKS, 4), -math.inf)
    vprev = np.empty((nc, 2))
    wprev = np.empty(2)
    L0 = complex(rec[0, 2], rec[0, 3])
    W = -math.atan2(rec[0, 3], 1.0 + rec[0, 2])     # -arg(1 + L) at the first sample
    for ci in range(nc):
        v0 = _disk_value2(L0, cdisk[ci])
        vprev[ci, 0], vprev[ci, 1] = -math.inf, v0
    wprev[0], wprev[1] = rec[0, 0], rec[0, 0]
    if keep:
        resp_w[k, 0], resp_L[k, 0] = rec[0, 0], L0
    ns = 1
    ends[k, 0], ends[k, 1], ends[k, 2] = L0, L0, L0
    ends[k, 3], ends[k, 4] = rec[0, 0], rec[0, 0]
    for j in range(1, ng):
        _copy(rec, j - 1, st, 0)
        _copy(rec, j, st, 1)
        dep[0] = 0
        top = 1
        while top > 0:
            top -= 1
            ia, ib = 2 * top, 2 * top + 1
            dp = dep[top]
            need = _needs_split(st, ia, ib)
            if need and (dp >= MAX_DEPTH or budget <= 0):
                unres += 1              # accepted although not resolved
                need = False
            if need:
                a, b = st[ia, 0], st[ib, 0]
                if a > 0:       # geometric midpoint; ln m = (ln a + ln b) / 2
                    m = math.sqrt(a * b)
                    lm = 0.5 * (st[ia, 1] + st[ib, 1])
                else:
                    m = 0.5 * b
                    lm = _log(m)
                budget -= 1
                # [a, m] goes on top of [m, b] so that samples come out in ascending order
                _copy(st, ia, st, ia + 2)
                _record(E, m, lm, st, ib + 2)
                _copy(st, ib + 2, st, ia)
                dep[top] = dp + 1
                dep[top + 1] = dp + 1
                top += 2
                continue
            # accepted interval: winding of 1 + L, crossings, disk peaks, samples
            W += _fwrap(st, ia, ib)
            if _gsign(st, ia) != _gsign(st, ib):
                ngc = _crossing(E, st, ia, ib, 0, gc_w, gc_L, k, ngc)
            if _psign(st, ia) != _psign(st, ib):
                npc = _crossing(E, st, ia, ib, 1, pc_w, pc_L, k, npc)
            b = st[ib, 0]
            Lb = complex(st[ib, 2], st[ib, 3])
            for ci in range(nc):
                v = _disk_value2(Lb, cdisk[ci])
                if vprev[ci, 1] >= vprev[ci, 0] and vprev[ci, 1] >= v:
                    _keep_peak(pk[ci], vprev[ci, 1], wprev[1], wprev[0], b)
                vprev[ci, 0], vprev[ci, 1] = vprev[ci, 1], v
            wprev[0], wprev[1] = wprev[1], b
            if keep and ns < resp_w.shape[1]:
                resp_w[k, ns], resp_L[k, ns] = b, Lb
            if ns == 1:
                ends[k, 1] = Lb
                ends[k, 4] = b
            ns += 1
            ends[k, 2] = Lb
    gc_n[k], pc_n[k], n_samp[k], n_unres[k] = ngc, npc, ns, unres
    # summed principal increments = arg(1+L) at the last sample - at the first + the
    # 2 pi corrections where 1 + L crossed the negative real axis
    wind[k] = W + math.atan2(ends[k, 2].imag, 1.0 + ends[k, 2].real)
    for ci in range(nc):
        if vprev[ci, 1] >= vprev[ci, 0]:            # rising to the last sample
            _keep_peak(pk[ci], vprev[ci, 1], wprev[1], wprev[0], wprev[1])
        best, wbest = -math.inf, wprev[1]
        for q in range(PEAKS):
            v, wq, a, b = pk[ci, q, 0], pk[ci, q, 1], pk[ci, q, 2], pk[ci, q, 3]
            if v == -math.inf:
                continue
            if v > best:
                best, wbest = v, wq
            if b > wq > a:
                vg, xg = _peak(E, a, wq, b, cdisk[ci])
                if vg > best:
                    best, wbest = vg, xg
            elif b > a:
                vg, xg = _golden(E, a, b, cdisk[ci])
                if vg > best:
                    best, wbest = vg, xg
        disk[k, ci], disk_w[k, ci] = math.sqrt(best), wbest


KEEP_CHUNK = 256
_CHUNK = 32                  # loops per scheduling chunk of the parallel scan


def _concat_scans(parts, chunk):
    """Concatenate the outputs of :func:`scan` on consecutive chunks of ``chunk`` loops."""
    out = {}
    for key, v in parts[0].items():
        if isinstance(v, tuple):
            idx = np.concatenate([p[key][0] + j * chunk for j, p in enumerate(parts)])
            out[key] = (idx,) + tuple(np.concatenate([p[key][i] for p in parts])
                                      for i in range(1, len(v)))
        else:
            out[key] = np.concatenate([p[key] for p in parts])
    return out


def scan(ld: LoopData, start, grid, cdisk, *, keep: bool, max_crossings: int = 64):
    """Refine, locate crossings, wind and find disk peaks for every loop (see module doc).

    Parameters
    ----------
    ld : LoopData
    start : ndarray of int, shape (N + 1,)
        Offsets of each loop's initial grid in ``grid``.
    grid : ndarray, shape (M,)
        Initial grids (rad/s, ascending within each loop).
    cdisk : sequence of float
        Centres ``c`` of the disk functions :math:`|1/(1+L) + c|` to maximise.
    keep : bool
        Return the refined samples.

    Returns
    -------
    dict
        ``gc``/``pc``: (idx, omega, L) flat crossings; ``wind`` (N,) summed principal
        increments of :math:`\arg(1+L)`; ``L_first``, ``L_second``, ``L_last`` (N,) and
        ``w_first``, ``w_second``; ``disk`` (N, nc) peaks and ``disk_w`` (N, nc) where;
        ``n_samples`` (N,); ``unresolved`` (N,) intervals accepted at the depth or sample
        limit while still failing the resolution test; ``response`` flat (idx, omega, L)
        when ``keep``;
        ``overflow`` (N,) bool where more crossings were found than stored.
    """
    N = start.size - 1
    if keep and N > KEEP_CHUNK:
        # the response buffers are (loops x the sample limit): bounded chunks of loops
        parts = []
        for k0 in range(0, N, KEEP_CHUNK):
            k1 = min(N, k0 + KEEP_CHUNK)
            sl = slice(k0, k1)
            sub = ld.take(sl)
            parts.append(scan(sub, start[k0:k1 + 1] - start[k0], grid[start[k0]:start[k1]],
                              cdisk, keep=True, max_crossings=max_crossings))
        return _concat_scans(parts, KEEP_CHUNK)
    cd = np.asarray(cdisk, float)
    maxc = max_crossings
    gc_w = np.zeros((N, maxc))
    gc_L = np.zeros((N, maxc), complex)
    pc_w = np.zeros((N, maxc))
    pc_L = np.zeros((N, maxc), complex)
    gc_n = np.zeros(N, np.int64)
    pc_n = np.zeros(N, np.int64)
    wind = np.zeros(N)
    ends = np.zeros((N, 5), complex)
    disk = np.zeros((N, cd.size))
    disk_w = np.zeros((N, cd.size))
    n_samp = np.zeros(N, np.int64)
    n_unres = np.zeros(N, np.int64)
    width = int(np.max(np.diff(start), initial=0)) + MAX_SAMPLES + 1 if keep else 1
    resp_w = np.zeros((N if keep else 1, width))
    resp_L = np.zeros((N if keep else 1, width), complex)
    start = np.ascontiguousarray(start, np.int64)
    grid = np.ascontiguousarray(grid, float)
    # loops with every factor modal, then the others (compiled with the Schur path)
    schur = ld.schur
    for rows, sch in ((np.flatnonzero(~schur), None),
                      (np.flatnonzero(schur), (ld.ft, ld.fb, ld.fc))):
        if rows.size:
            # small chunks of loops handed to threads as they come free (loops differ in
            # cost, and a core may be slowed by other work on a shared machine)
            with _quiet_compile(), numba.parallel_chunksize(_CHUNK):
                _scan(ld.pz, ld.fstart, ld.d, ld.fmap, sch, ld.tau, rows, start, grid, cd,
                      keep, gc_w, gc_L, gc_n, pc_w, pc_L, pc_n, wind, ends, disk, disk_w,
                      n_samp, n_unres, resp_w, resp_L)
    out = dict(wind=wind, L_first=ends[:, 0], L_second=ends[:, 1], L_last=ends[:, 2],
               w_first=ends[:, 3].real, w_second=ends[:, 4].real, disk=disk, disk_w=disk_w,
               n_samples=n_samp, unresolved=n_unres, overflow=(gc_n > maxc) | (pc_n > maxc))
    for name, w, L, n in (("gc", gc_w, gc_L, gc_n), ("pc", pc_w, pc_L, pc_n)):
        n = np.minimum(n, maxc)
        mask = np.arange(maxc)[None, :] < n[:, None]
        out[name] = (np.broadcast_to(np.arange(N)[:, None], mask.shape)[mask], w[mask], L[mask])
    if keep:
        mask = np.arange(width)[None, :] < np.minimum(n_samp, width)[:, None]
        out["response"] = (np.broadcast_to(np.arange(N)[:, None], mask.shape)[mask],
                           resp_w[mask], resp_L[mask])
    return out
