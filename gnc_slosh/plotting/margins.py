"""Margins against flight time (gain, phase, delay, disk) with the requirements."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import matplotlib.pyplot as plt
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..analysis.margins import MarginStack
    from ..description.controller import Requirements

__all__ = ["margins_plot", "margins_figures", "worst_index"]


def margins_plot(stack: MarginStack, *, axes: Sequence[Axes] | None = None,
                 gain_margin_db: float = 6.0, phase_margin_deg: float = 30.0,
                 delay_margin: float = 0.0, disk_margin: float = 0.0,
                 loop: str | None = None) -> dict[str, Any]:
    """Margins of a trajectory stack against flight time.

    Parameters
    ----------
    stack : MarginStack
        With ``times`` set.
    axes : sequence of 4 Axes, optional
        Panels for the gain (dB), phase (deg), delay (ms) and disk margins (default: a new
        pyplot figure).
    gain_margin_db, phase_margin_deg, delay_margin, disk_margin : float
        Requirements drawn as dashed lines (dB, deg, s, alpha; 0 = none).
    loop : str, optional
        Where the loop is broken (e.g. ``"delta_tvc"``), named in the title.

    Returns
    -------
    dict
        ``axes`` and ``lines`` (dict of Line2D), ``unstable`` (markers of unstable points).
    """
    if axes is None:
        _, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    t = stack.times if stack.times is not None else np.arange(len(stack), dtype=float)
    lines = {}
    lines["gm_upper"], = axes[0].plot(t, stack.gain_margin_upper_db, label="upper")
    lines["gm_lower"], = axes[0].plot(t, -stack.gain_margin_lower_db, label="lower (|dB|)")
    axes[0].axhline(gain_margin_db, color="tab:red", ls="--", lw=0.8)
    axes[0].set_ylabel("gain margin [dB]")
    axes[0].legend(loc="best", fontsize=8)
    lines["pm"], = axes[1].plot(t, stack.phase_margin_deg)
    axes[1].axhline(phase_margin_deg, color="tab:red", ls="--", lw=0.8)
    axes[1].set_ylabel("phase margin [deg]")
    lines["dm"], = axes[2].plot(t, 1e3 * stack.delay_margin)
    if delay_margin > 0:
        axes[2].axhline(1e3 * delay_margin, color="tab:red", ls="--", lw=0.8)
    axes[2].set_ylabel("delay margin [ms]")
    lines["disk"], = axes[3].plot(t, stack.disk_margin)
    if disk_margin > 0:
        axes[3].axhline(disk_margin, color="tab:red", ls="--", lw=0.8)
    axes[3].set_ylabel("disk margin alpha [-]")
    axes[3].set_xlabel("flight time [s]")
    bad = ~np.asarray(stack.closed_loop_stable, bool)
    unstable = []
    for a in axes:
        a.grid(True, alpha=0.3)
        if bad.any():
            lo = a.get_ylim()[0]
            unstable.append(a.plot(t[bad], np.full(bad.sum(), lo), "rx",
                                   label="closed loop unstable")[0])
    axes[0].set_title("frozen-time margins" + (f" of the loop broken at {loop}" if loop else ""))
    return {"axes": axes, "lines": lines, "unstable": unstable}


def margins_figures(stack: MarginStack, requirements: Requirements, *,
                    loop: str | None = None) -> dict[str, Figure]:
    """The margins report's figures as pyplot-free :class:`matplotlib.figure.Figure` objects.

    Parameters
    ----------
    stack : MarginStack
        With ``times`` and responses.
    requirements : gnc_slosh.description.controller.Requirements
        Margin requirements, drawn as exclusion regions and dashed lines.
    loop : str, optional
        Where the loop is broken, named in every title.

    Returns
    -------
    dict
        ``{"nichols", "margins", "bode_worst", "nyquist_worst"}`` -> Figure; the Bode and
        Nyquist plots are drawn at the worst time (first unstable, else smallest disk margin).
    """
    from matplotlib.figure import Figure

    from .nichols import bode_plot, nichols_plot, nyquist_plot

    req = requirements
    figs = {}
    fig = Figure(figsize=(9, 6.5), layout="constrained")
    nichols_plot(stack, ax=fig.add_subplot(), gain_margin_db=req.gain_margin_min_db,
                 phase_margin_deg=req.phase_margin_deg, loop=loop)
    figs["nichols"] = fig
    fig = Figure(figsize=(8, 9), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    margins_plot(stack, axes=axes, gain_margin_db=req.gain_margin_min_db,
                 phase_margin_deg=req.phase_margin_deg, delay_margin=req.delay_margin,
                 disk_margin=req.disk_margin, loop=loop)
    figs["margins"] = fig
    k = worst_index(stack)
    assert k is not None               # a margin stack holds at least one loop
    fig = Figure(figsize=(8, 6), layout="constrained")
    bode_plot(stack, k, axes=fig.subplots(2, 1, sharex=True), loop=loop)
    figs["bode_worst"] = fig
    fig = Figure(figsize=(6, 6), layout="constrained")
    nyquist_plot(stack, k, ax=fig.add_subplot(), loop=loop)
    figs["nyquist_worst"] = fig
    return figs


def worst_index(stack: MarginStack, sel: ArrayLike | None = None) -> int | None:
    """Index of the worst loop among ``sel`` (first unstable one, else smallest disk margin).

    Parameters
    ----------
    stack : MarginStack
        The margins of the loops.
    sel : array_like of bool, optional
        Mask of the loops considered, shape ``(len(stack),)`` (default all).

    Returns
    -------
    int or None
        Index into the stack of the first closed-loop unstable loop among ``sel``, else of
        the one with the smallest disk margin; None when ``sel`` selects none.
    """
    sel = np.ones(len(stack), bool) if sel is None else np.asarray(sel, bool)
    idx = np.flatnonzero(sel)
    if idx.size == 0:
        return None
    bad = idx[~np.asarray(stack.closed_loop_stable, bool)[idx]]
    if bad.size:
        return int(bad[0])
    return int(idx[np.nanargmin(stack.disk_margin[idx])])
