r"""Loop responses of a :class:`~._loopdata.LoopData` in vectorised numpy (no compilation).

:math:`L(j\omega) = e^{-j\omega\tau}\prod_f G_f(j\omega)` and :math:`dL/d\omega` by the
product rule, each factor summed over its real second-order terms or, for the factors in
complex Schur form, by back substitution: the arithmetic of the compiled evaluator
:mod:`._evaluate`, vectorised over samples.  The sums run term by term (a fixed order per
sample: a loop's values do not depend on the other samples of the batch).  Used by the numpy
scan of small stacks (:mod:`._npscan`) and by :func:`._evaluate.eval_flat`.
"""

from __future__ import annotations

import numpy as np

from numba.extending import register_jitable

from ._jit import JIT
from ._loopdata import LoopData

__all__ = ["evaluate", "modal_term"]


# plain Python on arrays here; compiled (and inlined by LLVM) where the kernels call it
@register_jitable(**JIT)
def modal_term(n0, n1, c0, c1, w, w2):
    r"""One second-order term :math:`G_t = (n_0 + jn_1\omega)/(c_0 - \omega^2 + jc_1\omega)`
    and its derivative :math:`dG_t/d\omega = (jn_1 - G_t\,dD/d\omega)/D`,
    :math:`dD/d\omega = -2\omega + jc_1`, in real arithmetic with one division
    (``w2`` = :math:`\omega^2`): (Re G, Im G, Re dG, Im dG).  Scalars in the compiled
    kernels, arrays in numpy."""
    dr = c0 - w2
    di = c1 * w
    inv = 1.0 / (dr * dr + di * di)
    ni = n1 * w
    tr = (n0 * dr + ni * di) * inv
    ti = (ni * dr - n0 * di) * inv
    er = 2.0 * w * tr + ti * c1            # j n1 - G dD/dw
    ei = n1 - tr * c1 + 2.0 * w * ti
    return tr, ti, (er * dr + ei * di) * inv, (ei * dr - er * di) * inv


def _modal(Z, dk, lo, hi, w):
    """G_f(jw), dG_f/dw of the factor in columns ``lo:hi`` of the terms ``Z`` (M, 4, nt)
    (:func:`._evaluate._modal`, the same arithmetic)."""
    gr = np.array(dk, float)
    gi = np.zeros_like(gr)
    hr = np.zeros_like(gr)
    hi_ = np.zeros_like(gr)
    w2 = w * w
    for i in range(lo, hi):
        tr, ti, ur, ui = modal_term(Z[:, 0, i], Z[:, 1, i], Z[:, 2, i], Z[:, 3, i], w, w2)
        gr += tr
        gi += ti
        hr += ur
        hi_ += ui
    return gr + 1j * gi, hr + 1j * hi_


def _schur(ld, m, dk, w):
    """G(jw), dG/dw of the Schur-form factors of rows ``m`` (back substitution in
    (jwI - T) x = Q^H b, then again for the derivative; :func:`._evaluate._schur`)."""
    T, b, c = ld.ft[m], ld.fb[m], ld.fc[m]
    nm = T.shape[1]
    s = 1j * w
    x = np.zeros((m.size, nm), complex)
    x2 = np.zeros_like(x)
    for i in range(nm - 1, -1, -1):
        den = s - T[:, i, i]
        x[:, i] = (b[:, i] + np.sum(T[:, i, i + 1:] * x[:, i + 1:], axis=-1)) / den
    for i in range(nm - 1, -1, -1):
        den = s - T[:, i, i]
        x2[:, i] = (x[:, i] + np.sum(T[:, i, i + 1:] * x2[:, i + 1:], axis=-1)) / den
    G = dk + np.sum(c * x, axis=-1)
    dG = np.sum(c * x2, axis=-1)
    return G, -1j * dG


def evaluate(ld: LoopData, idx, w):
    r"""Loop responses and their derivatives at per-sample frequencies.

    Parameters
    ----------
    ld, idx, w
        As ``ld, idx, omega`` of :func:`gnc_slosh._core._evaluate.eval_flat`.

    Returns
    -------
    L, dL : ndarray, shape (M,), complex
        :math:`L(j\omega)` (delay included) and :math:`dL/d\omega`, s.

    Notes
    -----
    :math:`L = e^{-j\omega\tau}\prod_f G_f`, :math:`dL/d\omega` by the product rule and
    :math:`d(Le^{-j\omega\tau})/d\omega = (dL/d\omega - j\tau L)e^{-j\omega\tau}`; the modal
    term :math:`G_t = (n_0 + jn_1\omega)/(c_0 - \omega^2 + jc_1\omega)` as in
    :func:`gnc_slosh._core._loopdata.second_order_terms`.
    """
    idx = np.asarray(idx, np.int64)
    w = np.asarray(w, float)
    fs = ld.fstart
    Z = ld.pz[idx]
    with np.errstate(all="ignore"):
        L = np.ones(idx.size, complex)
        dL = np.zeros(idx.size, complex)
        for f in range(fs.size - 1):
            dk = ld.d[idx, f]
            G, dG = _modal(Z, dk, fs[f], fs[f + 1], w)
            if ld.ft is not None:
                rows = ld.fmap[idx, f]
                sel = rows >= 0
                if sel.any():
                    G[sel], dG[sel] = _schur(ld, rows[sel], dk[sel], w[sel])
            if f == 0:
                L, dL = G, dG
            else:
                dL = dL * G + L * dG
                L = L * G
        tau = ld.tau[idx]
        d = tau != 0.0
        if d.any():
            ph = np.cos(w[d] * tau[d]) - 1j * np.sin(w[d] * tau[d])
            L[d], dL[d] = L[d] * ph, (dL[d] - 1j * tau[d] * L[d]) * ph
    return L, dL
