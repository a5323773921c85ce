r"""Wind inputs of the simulation: steady, altitude profile and discrete 1-cos gusts.

A wind is a pluggable input: any callable ``wind(t, altitude) -> W`` (arrays of the same
shape, m/s) can be given to :func:`gnc_slosh.simulation.simulate`; :func:`scenario_wind`
builds the one of a scenario file.  The value ``W`` becomes the lateral wind of the
pitch-plane model (``v_wind``, +z inertial) as set by the scenario's ``projection``:
``"normal"`` takes ``W`` as the horizontal wind in the pitch plane, positive blowing
downrange (a tailwind; negative: a headwind), and projects it on the flight-path normal,
:math:`v_w = W\sin\gamma` (+z taken on the downrange side of the path, so that at lift-off
+z points downrange); ``"lateral"`` takes ``W`` as ``v_wind`` itself.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..description.scenario import WindSpec

__all__ = ["WindFunction", "scenario_wind", "gust_shape"]

#: ``wind(t, altitude) -> W`` (m/s), vectorised over arrays of equal shape.
WindFunction = Callable[[np.ndarray, np.ndarray], np.ndarray]


def gust_shape(s: np.ndarray, length: float) -> np.ndarray:
    r"""The unit 1-cos gust :math:`\tfrac12(1 - \cos(2\pi s/\ell))` on :math:`0 \le s \le \ell`.

    Parameters
    ----------
    s : ndarray
        Distance (m) or time (s) since the onset.
    length : float
        Gust length :math:`\ell` in the same unit.

    Returns
    -------
    ndarray
        The shape, 0 outside :math:`[0, \ell]`, 1 at :math:`s = \ell/2`.

    Notes
    -----
    The discrete gust of MIL-F-8785C (sec. 3.7.4) with the ramp and the fall of equal
    length; its value and slope are zero at both ends, so the wind is continuous with a
    continuous derivative.  Its mean over the gust is 1/2.
    """
    s = np.asarray(s, float)
    inside = (s >= 0) & (s <= length)
    return np.where(inside, 0.5 * (1.0 - np.cos(2.0 * np.pi * s / length)), 0.0)


def scenario_wind(spec: WindSpec, *, altitude_at: Callable[[float], float] | None = None,
                  time_at: Callable[[float], float] | None = None) -> WindFunction:
    """The wind function of a scenario's ``[wind]`` table.

    Parameters
    ----------
    spec : WindSpec
        Steady value, profile and gusts.
    altitude_at, time_at : callable, optional
        Nominal altitude at a time and first time at an altitude (from the trajectory):
        needed only for a gust whose length is in altitude but whose onset is a time, or
        whose duration is in time but whose onset is an altitude.

    Returns
    -------
    callable
        ``wind(t, altitude) -> W`` (m/s): the sum of the steady wind, the profile (linear in
        altitude, held beyond its ends) and each gust (:func:`gust_shape` against the
        altitude above its onset or the time since it).
    """
    def wind(t: np.ndarray, altitude: np.ndarray) -> np.ndarray:
        t = np.asarray(t, float)
        h = np.asarray(altitude, float)
        w = np.full(np.broadcast(t, h).shape, spec.steady)
        if spec.profile_altitude is not None and spec.profile_wind is not None:
            w = w + np.interp(h, spec.profile_altitude, spec.profile_wind)
        for g in gusts:
            s = (h - g[1]) if g[0] == "altitude" else (t - g[1])
            w = w + g[3] * gust_shape(s, g[2])
        return w

    gusts: list[tuple[str, float, float, float]] = []
    for g in spec.gusts:
        if g.length is not None:        # measured in altitude
            h0 = g.onset_altitude if g.onset_altitude is not None else \
                _need(altitude_at)(float(g.onset_time))  # type: ignore[arg-type]
            gusts.append(("altitude", h0, g.length, g.amplitude))
        else:
            t0 = g.onset_time if g.onset_time is not None else \
                _need(time_at)(float(g.onset_altitude))  # type: ignore[arg-type]
            assert g.duration is not None
            gusts.append(("time", t0, g.duration, g.amplitude))
    return wind


def _need(f):
    if f is None:
        raise TypeError("scenario_wind: this gust mixes altitude and time; pass altitude_at "
                        "and time_at")
    return f
