r"""Compiled per-loop scan of SISO loop frequency responses (numba).

The margin engine (:mod:`gnc_slosh._core.margins`) needs, for every loop of a stack, a
frequency grid refined until the loop is resolved between samples, every gain and phase
crossing on it refined to machine precision, the winding of :math:`1 + L` and the peak of
:math:`|1/(1+L) + c|`.  The refinement is adaptive (each loop needs a different number of
samples), which vectorised numpy can only do on flat work lists at the price of many
temporaries; here each loop is scanned by a compiled depth-first bisection, loops run in
parallel (``prange``), and nothing is stored that the caller does not ask for.

Loop representation (:class:`LoopData`): a product of ``nf`` SISO factors, each in modal
form :math:`G_f(s) = d_f + \sum_i r_{fi}/(s - \lambda_{fi})` (padding entries have
:math:`r = 0`), or, for a factor whose eigenvector matrix is ill conditioned, by dense
solves of :math:`(sI - A_f)x = b_f`.  Then

.. math:: L(j\omega) = e^{-j\omega\tau}\prod_f G_f(j\omega), \qquad
          \frac{dL}{d\omega} \text{ by the product rule},\;
          \frac{dG_f}{d\omega} = -j\sum_i \frac{r_{fi}}{(j\omega-\lambda_{fi})^2}.

No transfer-function polynomial is formed anywhere.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

__all__ = ["LoopData", "loop_data", "eval_flat", "scan", "ev_modal", "ev_mixed"]

#: Phase change (rad) and log-magnitude change allowed between adjacent grid samples.
MAX_DPHASE = 0.35
MAX_DLOGMAG = 0.35
#: Below this |L| the refinement criterion is not enforced (gain margin > 60 dB).
MAG_FLOOR = 1e-3
MAG_CEIL = 1e8               # above this |L| the response is not resolved further
MAX_DEPTH = 45               # bisections of one initial interval
MAX_SAMPLES = 8000           # refinement samples per loop
NEWTON_ITERS = 30
ROOT_TOL = 1e-7              # residual for a refined crossing to be kept
GOLDEN_ITERS = 28
_STACK = 2 * MAX_DEPTH + 4


class LoopData(NamedTuple):
    """Stack of ``N`` SISO loops as products of ``nf`` factors (kernel container).

    Attributes
    ----------
    poles, res : ndarray, shape (N, nf, nm), complex
        Poles and residues of each factor (padding: pole -1, residue 0).
    d : ndarray, shape (N, nf)
        Feedthrough of each factor.
    ok : ndarray of bool, shape (N, nf)
        Modal form usable; False: evaluate by dense solves with ``fa, fb, fc``.
    fmap : ndarray of int, shape (N, nf)
        Row of ``fa, fb, fc`` for the factors with ``ok`` False, -1 otherwise; ``fmap[k, 0]
        == -2`` marks a loop whose factors are all in modal form (fast path).
    fa, fb, fc : ndarray, shapes (M, nm, nm), (M, nm), (M, nm)
        Dense data (padded with ``-I``, zeros) of the ill-conditioned factors.
    tau : ndarray, shape (N,)
        Pure delays, s.
    """

    poles: np.ndarray
    res: np.ndarray
    d: np.ndarray
    ok: np.ndarray
    fmap: np.ndarray
    fa: np.ndarray
    fb: np.ndarray
    fc: np.ndarray
    tau: np.ndarray


def loop_data(factors, tau) -> LoopData:
    """Assemble :class:`LoopData` from a list of single-input single-output ``ModalData``.

    Parameters
    ----------
    factors : sequence of gnc_slosh._core.freqresp.ModalData
        Factors of equal stack length ``N`` (the loop is their product).
    tau : ndarray, shape (N,)
        Pure delays, s.
    """
    N = factors[0].A.shape[0]
    nf = len(factors)
    nm = max(1, max(f.n for f in factors))
    poles = np.full((N, nf, nm), -1.0 + 0j)      # padding: pole -1 with residue 0
    res = np.zeros((N, nf, nm), complex)
    d = np.empty((N, nf))
    ok = np.empty((N, nf), bool)
    fmap = np.full((N, nf), -1, np.int64)
    bad = [(j, np.flatnonzero(~f.modal_ok)) for j, f in enumerate(factors)]
    M = sum(b.size for _, b in bad)
    fa = np.zeros((max(M, 1), nm, nm))
    fb = np.zeros((max(M, 1), nm))
    fc = np.zeros((max(M, 1), nm))
    row = 0
    for j, f in enumerate(factors):
        n = f.n
        poles[:, j, :n] = f.poles
        res[:, j, :n] = f.residues
        d[:, j] = f.D[:, 0, 0]
        ok[:, j] = f.modal_ok
        b = bad[j][1]
        if b.size:
            sl = slice(row, row + b.size)
            fa[sl] = -np.eye(nm)
            fa[sl, :n, :n] = f.A[b]
            fb[sl, :n] = f.B[b, :, 0]
            fc[sl, :n] = f.C[b, 0, :]
            fmap[b, j] = np.arange(row, row + b.size)
            row += b.size
    fmap[ok.all(axis=1), 0] = -2
    return LoopData(poles, res, d, ok, fmap, fa, fb, fc,
                    np.ascontiguousarray(np.broadcast_to(np.asarray(tau, float), (N,))))


_jit = dict(cache=True, error_model="numpy", fastmath=False)


@numba.njit(**_jit)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return math.nan


@numba.njit(**_jit)
def _eval_dense(fa, fb, fc, m, dk, s):
    """G(s), dG/dw of an ill-conditioned factor by dense solves of (sI - A) x = b."""
    nm = fa.shape[1]
    R = -fa[m].astype(np.complex128)
    for i in range(nm):
        R[i, i] += s
    rhs = fb[m].astype(np.complex128)
    x = np.linalg.solve(R, rhs)
    x2 = np.linalg.solve(R, x)
    G = dk + 0j
    dG = 0.0 + 0j
    for i in range(nm):
        G += fc[m, i] * x[i]
        dG += fc[m, i] * x2[i]
    return G, -1j * dG


@numba.njit(**_jit)
def _modal(poles, res, dk, k, f, w):
    """G_f(jw) and dG_f/dw of a factor in modal form (real arithmetic:
    q = 1/(jw - p) = (a - jb)/(a^2 + b^2), a = -Re p, b = w - Im p)."""
    gr, gi, dr, di = dk, 0.0, 0.0, 0.0
    for i in range(poles.shape[2]):
        r = res[k, f, i]
        rr, ri = r.real, r.imag
        p = poles[k, f, i]
        a = -p.real
        b = w - p.imag
        inv = 1.0 / (a * a + b * b)
        qr, qi = a * inv, -b * inv
        tr, ti = rr * qr - ri * qi, rr * qi + ri * qr
        gr += tr
        gi += ti
        dr += tr * qr - ti * qi
        di += tr * qi + ti * qr
    return complex(gr, gi), complex(di, -dr)          # dG = -j (dr + j di)


@numba.njit(**_jit)
def _delay(L, dL, t, w):
    if t != 0.0:
        ph = np.exp(-1j * w * t)
        return L * ph, (dL - 1j * t * L) * ph
    return L, dL


@numba.njit(**_jit)
def _eval_modal(poles, res, d, tau, k, w):
    """L(jw), dL/dw for a loop whose factors are all in modal form."""
    L, dL = _modal(poles, res, d[k, 0], k, 0, w)
    for f in range(1, poles.shape[1]):
        G, dG = _modal(poles, res, d[k, f], k, f, w)
        dL = dL * G + L * dG
        L = L * G
    return _delay(L, dL, tau[k], w)


@numba.njit(**_jit)
def _eval_mixed(poles, res, d, ok, fmap, fa, fb, fc, tau, k, w):
    """L(jw), dL/dw when some factor needs dense solves."""
    L, dL = 1.0 + 0j, 0.0 + 0j
    for f in range(poles.shape[1]):
        if ok[k, f]:
            G, dG = _modal(poles, res, d[k, f], k, f, w)
        else:
            G, dG = _eval_dense(fa, fb, fc, fmap[k, f], d[k, f], 1j * w)
        dL = dL * G + L * dG
        L = L * G
    return _delay(L, dL, tau[k], w)


@numba.njit(**_jit)
def ev_modal(poles, res, d, ok, fmap, fa, fb, fc, tau, k, w):
    """Evaluator for loops whose factors are all in modal form."""
    return _eval_modal(poles, res, d, tau, k, w)


@numba.njit(**_jit)
def ev_mixed(poles, res, d, ok, fmap, fa, fb, fc, tau, k, w):
    """Evaluator for any loop (dense solves for the ill-conditioned factors)."""
    return _eval_mixed(poles, res, d, ok, fmap, fa, fb, fc, tau, k, w)


@numba.njit(**_jit)
def _eval_flat(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, idx, omega, out, dout):
    for j in range(idx.size):
        out[j], dout[j] = ev(poles, res, d, ok, fmap, fa, fb, fc, tau, idx[j], omega[j])


def eval_flat(ld: LoopData, idx, omega, derivative: bool = False):
    """Loop responses at per-sample frequencies (flat layout; delay included)."""
    idx = np.ascontiguousarray(idx, np.int64)
    omega = np.ascontiguousarray(omega, float)
    out = np.empty(idx.size, complex)
    dout = np.empty(idx.size, complex)
    fast = ld.fmap[idx, 0] == -2
    for ev, sel in ((ev_modal, np.flatnonzero(fast)), (ev_mixed, np.flatnonzero(~fast))):
        if sel.size:
            o, do = np.empty(sel.size, complex), np.empty(sel.size, complex)
            _eval_flat(ev, *ld, idx[sel], omega[sel], o, do)
            out[sel], dout[sel] = o, do
    return (out, dout) if derivative else out


@numba.njit(**_jit)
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


@numba.njit(**_jit)
def _angle(z):
    return math.atan2(z.imag, z.real)


@numba.njit(**_jit)
def _div(a, b):
    """a / b for complex numbers, NaN (not an exception) when b == 0."""
    if b == 0:
        return complex(math.nan, math.nan)
    return a / b


@numba.njit(**_jit)
def _log(x):
    """ln x for x >= 0 (-inf at 0, NaN for NaN), without raising."""
    if x > 0.0:
        return math.log(x)
    if x == 0.0:
        return -math.inf
    return math.nan


@numba.njit(**_jit)
def _needs_split(wa, wb, La, Lb, dLa, dLb):
    """True when [wa, wb] must be bisected (see :func:`gnc_slosh._core.margins.refine`)."""
    if not (wb > wa * (1 + 1e-12) + 1e-300):
        return False
    aa, ab = abs(La), abs(Lb)
    if not (min(aa, ab) < MAG_CEIL):
        return False
    big = max(aa, ab) > MAG_FLOOR
    rot = _angle(_div(Lb, La))
    dph = abs(rot)
    dmag = abs(_log(ab) - _log(aa)) if aa > 0 and ab > 0 else math.inf
    dF = abs(_angle(_div(1.0 + Lb, 1.0 + La)))
    if big and (dph > MAX_DPHASE or dmag > MAX_DLOGMAG):
        return True
    if dF > MAX_DPHASE:
        return True
    if big and not math.isfinite(dph):
        return True
    hx = _log(wb / wa) if wa > 0 else math.inf
    if not math.isfinite(hx):
        return False
    qa, qb = _div(dLa, La), _div(dLb, Lb)
    if _hidden(_log(aa), _log(ab), wa * qa.real, wb * qb.real, hx):
        return True
    ha = _angle(-La)
    return big and _hidden(ha, ha + rot, wa * qa.imag, wb * qb.imag, hx)


@numba.njit(**_jit)
def _fun(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, w, kind):
    """ln|L| (kind 0) or arg(-L) (kind 1) and its omega-derivative."""
    L, dL = ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, w)
    q = _div(dL, L)
    if kind == 0:
        return _log(abs(L)), q.real
    return _angle(-L), q.imag


@numba.njit(**_jit)
def _newton(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, a, b, ya, yb, kind):
    """Safeguarded Newton on a bracket with a sign change; best iterate and its residual."""
    x = a if abs(ya) < abs(yb) else b
    fx, dfx = _fun(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, x, kind)
    xbest, fbest = x, fx
    for _ in range(NEWTON_ITERS):
        step = fx / dfx
        if fx == 0.0 or abs(step) <= 2e-16 * abs(x) or b - a <= 4e-16 * b:
            break
        xn = x - step
        if not math.isfinite(xn) or xn <= a or xn >= b:
            xn = 0.5 * (a + b)
        fn, dfn = _fun(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, xn, kind)
        if _sign(fn) == _sign(ya):
            a, ya = xn, fn
        else:
            b, yb = xn, fn
        if abs(fn) < abs(fbest):
            xbest, fbest = xn, fn
        x, fx, dfx = xn, fn, dfn
    return xbest, fbest


@numba.njit(**_jit)
def _disk_value(L, c):
    v = abs(_div(1.0 + 0j, 1.0 + L) + c)
    return math.inf if math.isnan(v) else v


@numba.njit(**_jit)
def _golden(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, a, b, c):
    """Golden-section maximisation of |1/(1+L) + c| on [a, b]; (max, argmax)."""
    gr = 0.5 * (math.sqrt(5.0) - 1)
    x1 = b - gr * (b - a)
    x2 = a + gr * (b - a)
    f1 = _disk_value(ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, x1)[0], c)
    f2 = _disk_value(ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, x2)[0], c)
    for _ in range(GOLDEN_ITERS):
        if f1 > f2:
            b = x2
            x2, f2 = x1, f1
            x1 = b - gr * (b - a)
            f1 = _disk_value(ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, x1)[0], c)
        else:
            a = x1
            x1, f1 = x2, f2
            x2 = a + gr * (b - a)
            f2 = _disk_value(ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, x2)[0], c)
    return (f1, x1) if f1 > f2 else (f2, x2)


@numba.njit(parallel=True, **_jit)
def _scan(ev, rows, poles, res, d, ok, fmap, fa, fb, fc, tau, start, grid, cdisk, keep,
          gc_w, gc_L, gc_n, pc_w, pc_L, pc_n, wind, ends, disk, disk_w, n_samp, resp_w, resp_L):
    maxc = gc_w.shape[1]
    nc = cdisk.size
    for jr in numba.prange(rows.size):
        k = rows[jr]
        i0, i1 = start[k], start[k + 1]
        ng = i1 - i0
        # values at the initial grid
        Lg = np.empty(ng, np.complex128)
        dLg = np.empty(ng, np.complex128)
        for j in range(ng):
            Lg[j], dLg[j] = ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, grid[i0 + j])
        # depth-first bisection stack
        sa = np.empty(_STACK)
        sb = np.empty(_STACK)
        sLa = np.empty(_STACK, np.complex128)
        sLb = np.empty(_STACK, np.complex128)
        sdA = np.empty(_STACK, np.complex128)
        sdB = np.empty(_STACK, np.complex128)
        sdep = np.empty(_STACK, np.int64)
        budget = MAX_SAMPLES
        ngc, npc, ns = 0, 0, 0
        W = 0.0
        best = np.full(nc, -math.inf)
        bw = np.zeros(nc)
        bl = np.zeros(nc)
        br = np.zeros(nc)
        pend = np.zeros(nc, np.bool_)
        w_prev = grid[i0] if ng else 0.0
        for j in range(ng):
            # every sample in ascending order passes through here (``wc``, ``Lc``)
            if j == 0:
                wc, Lc = grid[i0], Lg[0]
                for ci in range(nc):
                    v = _disk_value(Lc, cdisk[ci])
                    best[ci], bw[ci], bl[ci], br[ci], pend[ci] = v, wc, wc, wc, True
                if keep:
                    resp_w[k, 0], resp_L[k, 0] = wc, Lc
                ns = 1
                ends[k, 0], ends[k, 1] = Lc, Lc
                ends[k, 3] = wc
                ends[k, 4] = wc
                continue
            top = 0
            sa[0], sb[0] = grid[i0 + j - 1], grid[i0 + j]
            sLa[0], sLb[0], sdA[0], sdB[0] = Lg[j - 1], Lg[j], dLg[j - 1], dLg[j]
            sdep[0] = 0
            top = 1
            while top > 0:
                top -= 1
                a, b = sa[top], sb[top]
                La, Lb, dA, dB, dep = sLa[top], sLb[top], sdA[top], sdB[top], sdep[top]
                if dep < MAX_DEPTH and budget > 0 and _needs_split(a, b, La, Lb, dA, dB):
                    m = math.sqrt(a * b) if a > 0 else 0.5 * b
                    Lm, dM = ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, m)
                    budget -= 1
                    # right half below left half: the left one is popped first
                    sa[top], sb[top], sLa[top], sLb[top] = m, b, Lm, Lb
                    sdA[top], sdB[top], sdep[top] = dM, dB, dep + 1
                    sa[top + 1], sb[top + 1], sLa[top + 1], sLb[top + 1] = a, m, La, Lm
                    sdA[top + 1], sdB[top + 1], sdep[top + 1] = dA, dM, dep + 1
                    top += 2
                    continue
                # accepted interval [a, b]: crossings, winding, disk peak
                Fa, Fb = 1.0 + La, 1.0 + Lb
                dw = _angle(_div(Fb, Fa))
                if math.isfinite(dw):
                    W += dw
                else:
                    W = math.nan
                ga, gb = _log(abs(La)), _log(abs(Lb))
                if math.isfinite(ga) and math.isfinite(gb) and _sign(ga) != _sign(gb):
                    x, fx = _newton(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, a, b, ga, gb, 0)
                    if math.isfinite(fx) and abs(fx) < ROOT_TOL and \
                            not (ngc > 0 and abs(x - gc_w[k, min(ngc, maxc) - 1]) <= 1e-10 * x):
                        if ngc < maxc:
                            gc_w[k, ngc] = x
                            gc_L[k, ngc] = ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, x)[0]
                        ngc += 1
                ha, hb = _angle(-La), _angle(-Lb)
                if _sign(ha) != _sign(hb) and abs(hb - ha) < math.pi and abs(La) > 0 \
                        and abs(Lb) > 0:
                    x, fx = _newton(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, a, b, ha, hb, 1)
                    if math.isfinite(fx) and abs(fx) < ROOT_TOL and \
                            not (npc > 0 and abs(x - pc_w[k, min(npc, maxc) - 1]) <= 1e-10 * x):
                        if npc < maxc:
                            pc_w[k, npc] = x
                            pc_L[k, npc] = ev(poles, res, d, ok, fmap, fa, fb, fc, tau, k, x)[0]
                        npc += 1
                for ci in range(nc):
                    v = _disk_value(Lb, cdisk[ci])
                    if pend[ci]:
                        br[ci] = b
                        pend[ci] = False
                    if v > best[ci]:
                        best[ci], bw[ci], bl[ci], br[ci], pend[ci] = v, b, a, b, True
                if keep and ns < resp_w.shape[1]:
                    resp_w[k, ns], resp_L[k, ns] = b, Lb
                if ns == 1:
                    ends[k, 1] = Lb
                    ends[k, 4] = b
                ns += 1
                ends[k, 2] = Lb
        gc_n[k], pc_n[k], n_samp[k] = ngc, npc, ns
        wind[k] = W
        for ci in range(nc):
            disk_w[k, ci] = bw[ci]
            if ng > 1 and br[ci] > bl[ci]:
                v, x = _golden(ev, poles, res, d, ok, fmap, fa, fb, fc, tau, k, bl[ci], br[ci],
                               cdisk[ci])
                if v > best[ci]:
                    best[ci] = v
                    disk_w[k, ci] = x
            disk[k, ci] = best[ci]
    return 0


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
        ``n_samples`` (N,); ``response`` flat (idx, omega, L) when ``keep``;
        ``overflow`` (N,) bool where more crossings were found than stored.
    """
    N = start.size - 1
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
    width = int(np.max(np.diff(start), initial=0)) + MAX_SAMPLES + 1 if keep else 1
    resp_w = np.zeros((N if keep else 1, width))
    resp_L = np.zeros((N if keep else 1, width), complex)
    fast = ld.fmap[:, 0] == -2
    for ev, rows in ((ev_modal, np.flatnonzero(fast)), (ev_mixed, np.flatnonzero(~fast))):
        if rows.size:
            _scan(ev, rows, *ld, np.ascontiguousarray(start, np.int64),
                  np.ascontiguousarray(grid, float), cd, keep, gc_w, gc_L, gc_n, pc_w, pc_L,
                  pc_n, wind, ends, disk, disk_w, n_samp, resp_w, resp_L)
    out = dict(wind=wind, L_first=ends[:, 0], L_second=ends[:, 1], L_last=ends[:, 2],
               w_first=ends[:, 3].real, w_second=ends[:, 4].real, disk=disk, disk_w=disk_w,
               n_samples=n_samp, overflow=(gc_n > maxc) | (pc_n > maxc))
    for name, w, L, n in (("gc", gc_w, gc_L, gc_n), ("pc", pc_w, pc_L, pc_n)):
        n = np.minimum(n, maxc)
        mask = np.arange(maxc)[None, :] < n[:, None]
        out[name] = (np.broadcast_to(np.arange(N)[:, None], mask.shape)[mask], w[mask], L[mask])
    if keep:
        mask = np.arange(width)[None, :] < np.minimum(n_samp, width)[:, None]
        out["response"] = (np.broadcast_to(np.arange(N)[:, None], mask.shape)[mask],
                           resp_w[mask], resp_L[mask])
    return out
