"""Time histories of a simulation against its requirement limits."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import matplotlib.pyplot as plt

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..simulation import SimulationResult

__all__ = ["simulation_plot", "close_figure"]


def simulation_plot(result: SimulationResult, *, axes: Sequence[Axes] | None = None,
                    title: str | None = None) -> dict[str, Any]:
    """Angle of attack and q-alpha (with the envelope), TVC deflection and rate (with the
    limits), active slosh angles and attitude error against time (alpha and q-alpha are not
    drawn where the dynamic pressure is below 1 % of its peak: near lift-off).

    Parameters
    ----------
    result : SimulationResult
        One run (not a batch).
    axes : sequence of 5 Axes, optional
        Panels (default: a new pyplot figure, 5 rows).
    title : str, optional
        Figure title.

    Returns
    -------
    dict
        ``figure``, ``axes`` and the ``lines`` drawn per panel.  Angles in degrees, q-alpha in
        kPa deg (presentation units).
    """
    if result.batch:
        raise ValueError("simulation_plot draws one run, not a batch")
    fig: Any
    if axes is None:
        fig, ax = plt.subplots(5, 1, figsize=(9, 13), sharex=True)
        axes = list(ax)
    else:
        fig = axes[0].figure
    t = result.t
    deg = np.degrees
    lines: dict[str, list] = {k: [] for k in ("alpha", "q_alpha", "delta", "rate", "slosh",
                                              "attitude")}
    req = result.scenario.requirements
    a0 = axes[0]
    # near lift-off (a few m/s of airspeed) alpha is large and meaningless: not drawn where
    # the dynamic pressure is below 1 % of its peak over the run
    qd = np.asarray(result["dynamic_pressure"])
    airy = qd >= 0.01 * np.max(qd) if qd.size and np.max(qd) > 0 else np.ones(t.shape, bool)
    lines["alpha"] += a0.plot(t, deg(np.where(airy, result["alpha"], np.nan)), label="alpha")
    if req.max_alpha is not None:
        for s in (1, -1):
            lines["alpha"] += a0.plot(t, np.full(t.shape, s * deg(req.max_alpha)), "r--",
                                      lw=0.8, label="limit" if s > 0 else None)
    a0.set_ylabel("alpha [deg]")
    a0.legend(loc="upper right", fontsize=8)
    a1 = axes[1]
    qa = result["q_alpha"]
    lines["q_alpha"] += a1.plot(t, deg(np.where(airy, qa, np.nan)) / 1e3, label="q alpha")
    lim = req.q_alpha_limit(t=t, mach=result["mach"])
    if lim is not None:
        for s in (1, -1):
            lines["q_alpha"] += a1.plot(t, s * deg(lim) / 1e3, "r--", lw=0.8,
                                        label="envelope" if s > 0 else None)
    a1.set_ylabel("q alpha [kPa deg]")
    a1.legend(loc="upper right", fontsize=8)
    a2 = axes[2]
    lines["delta"] += a2.plot(t, deg(result["delta_tvc"]), label="delta_tvc")
    lines["delta"] += a2.plot(t, deg(result["delta_tvc_cmd"]), lw=0.7, alpha=0.7,
                              label="delta_tvc_cmd")
    for s in (1, -1):
        lines["delta"] += a2.plot(t, np.full(t.shape, s * deg(result.max_deflection)), "r--",
                                  lw=0.8, label="position limit" if s > 0 else None)
    a2.set_ylabel("TVC [deg]")
    a2.legend(loc="upper right", fontsize=8)
    ar = a2.twinx()
    lines["rate"] += ar.plot(t, deg(result["delta_tvc_rate"]), color="tab:green", lw=0.7,
                             label="rate")
    ar.set_ylim(-1.1 * deg(result.max_rate), 1.1 * deg(result.max_rate))
    ar.set_ylabel("TVC rate [deg/s] (axis = limit)")
    a3 = axes[3]
    for k, name in enumerate(result.slosh_names):
        ang = np.where(result.slosh_active[:, k], result[f"slosh_{name}"], np.nan)
        lines["slosh"] += a3.plot(t, deg(ang), lw=0.8, label=name)
    if req.max_slosh_angle is not None:
        for s in (1, -1):
            lines["slosh"] += a3.plot(t, np.full(t.shape, s * deg(req.max_slosh_angle)), "r--",
                                      lw=0.8)
    a3.set_ylabel("slosh angle [deg]")
    if result.slosh_names:
        a3.legend(loc="upper right", fontsize=7, ncol=2)
    a4 = axes[4]
    lines["attitude"] += a4.plot(t, deg(result["theta"]), label="theta (attitude error)")
    if req.max_attitude_error is not None:
        for s in (1, -1):
            lines["attitude"] += a4.plot(t, np.full(t.shape, s * deg(req.max_attitude_error)),
                                         "r--", lw=0.8)
    a4.set_ylabel("attitude error [deg]")
    a4.set_xlabel("time [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return {"figure": fig, "axes": list(axes) + [ar], "lines": lines}


def close_figure(fig: Any) -> None:
    """Release a pyplot figure once it is saved (long runs of the command line).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure made by :func:`simulation_plot`.
    """
    plt.close(fig)
