r"""Compiled pole-zero residues of stacks of SISO systems (numba).

For :math:`G(s) = k\prod_j (s - z_j)/\prod_i (s - p_i)` with simple poles, the residue at
:math:`p_i` is :math:`r_i = k\prod_j (p_i - z_j)/\prod_{l \ne i}(p_i - p_l)` (partial
fractions; e.g. Kailath, *Linear Systems*, 1980, Sec. 6.2).  The products are accumulated
as ratios, one zero over one pole at a time, so that they neither overflow nor underflow
for spectra of very different magnitudes.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["pole_zero_residues"]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _residues(lam, z, gain, res, gap):
    # serial and without the GIL: called from the worker threads of freqresp.stacked (one
    # chunk each); a parallel kernel launched from several threads at once would need a
    # thread-safe numba threading layer, which not every installation has
    N, n = lam.shape
    m = z.shape[1]
    for k in range(N):
        g = math.inf
        for i in range(n):
            p = lam[k, i]
            acc = gain[k] + 0j
            jz = 0
            for l in range(n):
                if l == i:
                    continue
                dp = p - lam[k, l]
                g = min(g, abs(dp))
                # the next finite zero goes with this pole
                while jz < m and not (math.isfinite(z[k, jz].real)
                                      and math.isfinite(z[k, jz].imag)):
                    jz += 1
                if dp == 0:                 # repeated pole: no simple residue
                    acc = complex(math.nan, math.nan)
                    if jz < m:
                        jz += 1
                elif jz < m:
                    acc *= (p - z[k, jz]) / dp
                    jz += 1
                else:
                    acc /= dp
            while jz < m:
                if math.isfinite(z[k, jz].real) and math.isfinite(z[k, jz].imag):
                    acc *= p - z[k, jz]
                jz += 1
            res[k, i] = acc
        gap[k] = g


def pole_zero_residues(lam, z, gain):
    """Residues (N, n) and the smallest pole separation (N,) of each system.

    Parameters
    ----------
    lam : ndarray, shape (N, n), complex
        Poles.
    z : ndarray, shape (N, m), complex
        Zeros, NaN where absent.
    gain : ndarray, shape (N,)
        High-frequency gain :math:`k`.
    """
    lam = np.ascontiguousarray(lam, complex)
    z = np.ascontiguousarray(z, complex)
    gain = np.ascontiguousarray(gain, float)
    res = np.empty(lam.shape, complex)
    gap = np.empty(lam.shape[0])
    _residues(lam, z, gain, res, gap)
    return res, gap
