"""Figures of a dispersion run: margin bands vs time, tornado chart, unstable fraction per mode,
Nichols cloud of the dispersed loops at the worst times."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import matplotlib.pyplot as plt

from ..analysis.margins import point_response
from .nichols import _exclusion_region, _ref, nichols_coordinates, wrap_phase

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..description.controller import Requirements
    from ..dispersions.sensitivity import Sensitivity
    from ..dispersions.statistics import MarginBands

__all__ = ["margin_bands_plot", "tornado_plot", "unstable_fraction_plot", "nichols_cloud_plot",
           "dispersion_figures", "close_figures"]

_PANELS: tuple[tuple[str, str, Callable[[np.ndarray], np.ndarray]], ...] = (
    ("gain_margin_upper", "GM upper [dB]", lambda a: 20 * np.log10(a)),
           ("gain_margin_lower", "GM lower [|dB|]", lambda a: -20 * np.log10(a)),
           ("phase_margin", "phase margin [deg]", np.degrees),
           ("delay_margin", "delay margin [ms]", lambda a: 1e3 * a),
           ("disk_margin", "disk margin alpha [-]", lambda a: a))


def margin_bands_plot(bands: MarginBands, requirements: Requirements, *,
                      axes: Sequence[Axes] | None = None) -> dict[str, Any]:
    """Minimum and percentile bands of each margin against flight time, requirement lines.

    Parameters
    ----------
    bands : MarginBands
        From :func:`gnc_slosh.dispersions.statistics.margin_bands`.
    requirements : Requirements
        Drawn as dashed red lines (those that are set).
    axes : sequence of 5 Axes, optional
        One panel per margin: upper and lower gain margin (dB), phase margin (deg), delay
        margin (ms), disk margin (default: a new pyplot figure).

    Returns
    -------
    dict
        ``axes`` and ``lines`` (dict of Line2D per margin and percentile).
    """
    if axes is None:
        _, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 11))
    req = {"gain_margin_upper": requirements.gain_margin_upper_db,
           "gain_margin_lower": requirements.gain_margin_lower_db,
           "phase_margin": requirements.phase_margin_deg,
           "delay_margin": 1e3 * requirements.delay_margin,
           "disk_margin": requirements.disk_margin}
    t = bands.times
    lines: dict[tuple[str, str | float], Any] = {}
    with np.errstate(divide="ignore", invalid="ignore"):
        for ax, (key, label, conv) in zip(axes, _PANELS):
            mn = conv(bands.minimum[key])
            lines[(key, "min")], = ax.plot(t, np.where(np.isfinite(mn), mn, np.nan), "k-",
                                           lw=1.2, label="minimum")
            for q, row in zip(bands.percentiles, bands.bands[key]):
                y = conv(row)
                lines[(key, q)], = ax.plot(t, np.where(np.isfinite(y), y, np.nan), lw=0.9,
                                           label=f"{q:g} %")
            if req[key]:
                ax.axhline(req[key], color="tab:red", ls="--", lw=0.8)
            ax.set_ylabel(label, fontsize=8)
            ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("flight time [s]")
    axes[0].set_title("margins over the dispersed vehicles (unstable samples count as worst)")
    return {"axes": axes, "lines": lines}


def tornado_plot(sens: Sensitivity, margin: str = "disk_margin", *, kind: str = "spearman",
                 ax: Axes | None = None, top: int = 12) -> dict[str, Any]:
    """Tornado chart: rank correlation of each parameter with one margin, largest first.

    Parameters
    ----------
    sens : Sensitivity
        From :func:`gnc_slosh.dispersions.sensitivity.sensitivity`.
    margin : str
        The margin (a field of the sensitivity, such as ``"disk_margin"``).
    kind : {"spearman", "prcc"}
        Spearman rank correlation, or partial rank correlation coefficient.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new pyplot figure).
    top : int
        Parameters shown.

    Returns
    -------
    dict
        ``ax`` and ``bars``.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 0.35 * min(top, len(sens.names)) + 1.2))
    r = np.asarray(getattr(sens, kind)[margin], float)
    order = np.argsort(-np.nan_to_num(np.abs(r)), kind="stable")[:top][::-1]
    bars = ax.barh(np.arange(order.size), np.nan_to_num(r[order]),
                   color=["tab:red" if v < 0 else "tab:blue" for v in np.nan_to_num(r[order])])
    ax.set_yticks(np.arange(order.size), [sens.names[i] for i in order], fontsize=8)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlim(-1, 1)
    ax.set_xlabel(f"{'Spearman' if kind == 'spearman' else 'partial'} rank correlation with "
                  f"the worst {margin} [-]")
    ax.set_title(f"sensitivity ({sens.n} samples)")
    return {"ax": ax, "bars": bars}


def unstable_fraction_plot(times: np.ndarray, fraction: np.ndarray, modes: Sequence[str],
                           actuators: Sequence[str], *, ax: Axes | None = None) -> dict[str, Any]:
    """Fraction of the dispersed vehicles in which each slosh mode is phase unstable vs time.

    Parameters
    ----------
    times : ndarray, (n_t,)
        Flight times, s.
    fraction : ndarray, (n_t, n_a, n_s)
        From :func:`gnc_slosh.dispersions.statistics.unstable_fraction` (fraction in
        [0, 1], drawn in %).
    modes, actuators : sequence of str
        Names of the slosh modes and actuators (the last two axes of ``fraction``).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (default: a new pyplot figure).

    Returns
    -------
    dict
        ``ax`` and ``lines`` keyed by (actuator, mode).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.5))
    lines = {}
    for a, act in enumerate(actuators):
        for s, mode in enumerate(modes):
            lines[(act, mode)], = ax.plot(times, 100 * fraction[:, a, s],
                                          ls="-" if act == "tvc" else "--",
                                          label=f"{mode} ({act})")
    ax.set_ylim(-2, 102)
    ax.set_xlabel("flight time [s]")
    ax.set_ylabel("phase-unstable samples [%]")
    ax.set_title("slosh modes phase unstable (coupled-model verdict)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best")
    return {"ax": ax, "lines": lines}


def nichols_cloud_plot(loops: list, times: np.ndarray, *, highlight: int | None = None,
                       nominal: int | None = None, gain_margin_db: float = 6.0,
                       phase_margin_deg: float = 30.0,
                       db_limits: tuple[float, float] = (-40.0, 40.0),
                       axes: list | None = None) -> dict:
    r"""Nichols cloud: the loci of every dispersed loop at each of a few flight times.

    Parameters
    ----------
    loops : list of (ndarray, MarginStack)
        :func:`gnc_slosh.dispersions.evaluate.sample_loops`: per group the ``(sample, time)``
        rows of its loops and their margins with responses.
    times : ndarray, shape (n_t,)
        The flight times of those rows, s (one panel each).
    highlight : int, optional
        Sample drawn in red (the worst one).
    nominal : int, optional
        Sample drawn in black (the nominal vehicle).
    gain_margin_db, phase_margin_deg : float
        Half-sizes of the exclusion region around the critical point, dB and deg.
    db_limits : (float, float)
        Gain range shown, dB.
    axes : sequence of Axes, optional
        One per time.

    Returns
    -------
    dict
        ``axes`` and ``lines`` (per panel, the number of loci with something drawn in the
        gain range).

    Notes
    -----
    Phases are unwrapped along each loop's refined grid, put on the branch where the first
    gain crossover lies in (-360, 0] deg and wrapped into [-360, 0] deg
    (:func:`gnc_slosh.plotting.nichols.wrap_phase`), where every critical point
    :math:`-180° + k\,360°` falls on -180 deg; the exclusion region is the rectangle
    :math:`|\Delta\phi| <` ``phase_margin_deg``, :math:`|G| <` ``gain_margin_db`` around it
    (EUCASS 2023 Fig. 7).
    """
    times = np.atleast_1d(np.asarray(times, float))
    if axes is None:
        _, grid = plt.subplots(1, times.size, figsize=(5.0 * times.size, 4.5), squeeze=False)
        axes = list(grid[0])
    counts = [0] * times.size
    for rows, stack in loops:
        for k in range(len(stack)):
            sample, j = int(rows[k, 0]), int(rows[k, 1])
            w, L = point_response(stack, k)
            if w.size < 2:
                continue
            ph, mag = nichols_coordinates(L, _ref(stack, k, w))
            keep = np.isfinite(mag) & (mag > db_limits[0] - 20) & (mag < db_limits[1] + 20)
            style = (dict(color="tab:red", lw=1.6, zorder=4) if sample == highlight else
                     dict(color="black", lw=1.2, zorder=3) if sample == nominal else
                     dict(color="tab:blue", lw=0.5, alpha=0.35, zorder=2))
            drawn = False
            for phw, idx in wrap_phase(np.where(keep, ph, np.nan), (-360.0, 0.0)):
                if idx.size >= 2:
                    axes[j].plot(phw, mag[idx], **style)
                    drawn = True
            counts[j] += drawn
    for j, ax in enumerate(axes):
        _exclusion_region(ax, -180.0, gain_margin_db, phase_margin_deg)
        ax.set_xlim(-360.0, 0.0)
        ax.set_ylim(*db_limits)
        ax.set_xlabel("open-loop phase [deg] (wrapped into [-360, 0])")
        ax.set_ylabel("open-loop gain [dB]")
        ax.set_title(f"t = {times[j]:.4g} s: {counts[j]} dispersed loops"
                     + (" (red: worst at the worst time)" if highlight is not None else "")
                     + (" (black: nominal)" if nominal is not None else ""),
                     fontsize=9)
        ax.grid(True, alpha=0.3)
    return {"axes": list(axes), "lines": counts}


def dispersion_figures(bands: MarginBands, requirements: Requirements, sens: Sensitivity,
                       times: np.ndarray, fraction: np.ndarray, modes: Sequence[str],
                       actuators: Sequence[str],
                       margin: str = "disk_margin") -> dict[str, Figure]:
    """The report's figures of a dispersion run (drawn with pyplot; see :func:`close_figures`).

    Parameters
    ----------
    bands, requirements
        As in :func:`margin_bands_plot`.
    sens
        As in :func:`tornado_plot`.
    times, fraction, modes, actuators
        As in :func:`unstable_fraction_plot`.
    margin : str
        The margin of the tornado chart.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        ``{"margin_bands", "tornado", "unstable_fraction"}``.
    """
    figs = {"margin_bands": margin_bands_plot(bands, requirements)["axes"][0].figure,
            "tornado": tornado_plot(sens, margin)["ax"].figure,
            "unstable_fraction": unstable_fraction_plot(times, fraction, modes,
                                                        actuators)["ax"].figure}
    for f in figs.values():
        f.tight_layout()
    return figs


def close_figures(figs: Mapping[str, Figure]) -> None:
    """Close the figures of :func:`dispersion_figures` (free their memory).

    Parameters
    ----------
    figs : dict of str to matplotlib.figure.Figure
        As returned by :func:`dispersion_figures`.
    """
    for f in figs.values():
        plt.close(f)
