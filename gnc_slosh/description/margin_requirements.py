r"""One margin-requirement type and its one evaluator (issue 25): used by ``gnc-slosh margins``
(a controller file's ``[requirements]``), ``gnc-slosh dispersions`` and ``gnc-slosh tune``
(a requirements file's ``[margins]``).

:meth:`MarginRequirements.deficits` gives signed deficits, goal minus achieved in the goal's
unit (<= 0 met); :attr:`MarginDeficits.met` is the boolean view.  One rule for a margin that
is not defined (an unstable loop, a NaN, a disk margin <= 0): the deficit is ``inf``, a
failure of every requirement, never a pass.
"""

from __future__ import annotations

from dataclasses import InitVar, dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ._fields import Check, set_fields

__all__ = ["MarginRequirements", "MarginDeficits", "MARGIN_BOUNDS"]

#: The one set of bounds: each value in [0, bound) (the delay margin in [0, bound]).
MARGIN_BOUNDS = {"gain_margin_upper_db": 40.0, "gain_margin_lower_db": 40.0,
                 "phase_margin_deg": 180.0, "disk_margin": 2.0, "delay_margin": 1.0}


@dataclass(frozen=True)
class MarginRequirements:
    r"""Margin requirements at the loop break (presentation units where suffixed).

    Attributes
    ----------
    gain_margin_upper_db : float
        Required upper gain margin, dB (GM+ >= value), in [0, 40).
    gain_margin_lower_db : float
        Magnitude of the required lower gain margin, dB (GM- <= -value), in [0, 40).
    phase_margin_deg : float
        Required phase margin, deg, in [0, 180).
    delay_margin : float
        Required delay margin, s (0: none), in [0, 1].
    disk_margin : float
        Required symmetric disk margin alpha (0: none), in [0, 2).
    gain_margin_db : float, optional
        Input only: sets both gain margins (a controller file's ``gain_margin_db``); read
        back, the smaller of the two (one number for a symmetric drawing).

    Raises
    ------
    InputError
        A value that is not a finite number in its range.

    Notes
    -----
    The gain and phase requirements are the Nichols exclusion region around the critical
    point (EUCASS 2023, Fig. 7, 6 dB / 30 deg): :math:`-GM_- < 20\log_{10}|L| < GM_+` and
    :math:`|\arg(-L)| < PM` at one frequency.  A controller file's ``gain_margin_db`` is input
    sugar for ``gain_margin_upper_db = gain_margin_lower_db``.
    """

    gain_margin_upper_db: float = 6.0
    gain_margin_lower_db: float = 6.0
    phase_margin_deg: float = 30.0
    delay_margin: float = 0.0
    disk_margin: float = 0.0
    gain_margin_db: InitVar[float | None] = None

    def __post_init__(self, gain_margin_db: float | None):
        c = Check("MarginRequirements")
        if gain_margin_db is not None:   # the sugar: upper = lower
            gm = c.number("gain_margin_db", gain_margin_db, nonnegative=True)
            if not gm < MARGIN_BOUNDS["gain_margin_upper_db"]:
                c.fail("gain_margin_db", gm,
                       f"must be below {MARGIN_BOUNDS['gain_margin_upper_db']:g} dB")
            set_fields(self, gain_margin_upper_db=gm, gain_margin_lower_db=gm)
        for k, hi in MARGIN_BOUNDS.items():
            v = c.number(k, getattr(self, k), nonnegative=True)
            if not (v <= hi if k == "delay_margin" else v < hi):
                c.fail(k, v, f"must be {'at most' if k == 'delay_margin' else 'below'} "
                             f"{hi:g}" + {"phase_margin_deg": " deg", "delay_margin": " s",
                                          "disk_margin": ""}.get(k, " dB"))
            set_fields(self, **{k: v})

    @property
    def gain_margin_min_db(self) -> float:
        """The smaller of the two gain margins, dB (one number for a symmetric drawing; also
        read as ``gain_margin_db``)."""
        return min(self.gain_margin_upper_db, self.gain_margin_lower_db)

    @property
    def is_symmetric(self) -> bool:
        """Upper and lower gain margins equal."""
        return self.gain_margin_upper_db == self.gain_margin_lower_db

    def deficits(self, stable: ArrayLike, gain_margin_upper_db: ArrayLike,
                 gain_margin_lower_db: ArrayLike, phase_margin_deg: ArrayLike,
                 disk_margin: ArrayLike, delay_margin: ArrayLike) -> "MarginDeficits":
        """Signed deficits of margins of any common shape.

        Parameters
        ----------
        stable : array_like of bool
            Closed loop stable.
        gain_margin_upper_db, gain_margin_lower_db : array_like
            Upper (> 0) and lower (< 0) gain margins, dB (+-inf: none).
        phase_margin_deg : array_like
            Phase margin, deg (inf: no crossover).
        disk_margin : array_like
            Symmetric disk margin alpha.
        delay_margin : array_like
            Delay margin, s.

        Returns
        -------
        MarginDeficits

        Notes
        -----
        Deficit = goal - achieved (the lower gain margin: achieved + goal, both in dB, the
        margin negative); the margins are defined where the loop is stable, the disk margin
        > 0 and no margin is NaN (an overflowed or failed evaluation); elsewhere every deficit
        is ``inf``, stability included (undefined is a failure, never a pass).
        """
        st = np.asarray(stable, bool)
        margins = [np.asarray(x, float) for x in (gain_margin_upper_db, gain_margin_lower_db,
                                                   phase_margin_deg, disk_margin, delay_margin)]
        with np.errstate(invalid="ignore", divide="ignore"):
            disk = margins[3]
            defined = st & (disk > 0)
            for x in margins:
                defined = defined & ~np.isnan(x)

            def d(x):
                return np.where(defined, np.nan_to_num(np.asarray(x, float), nan=np.inf,
                                                       neginf=-1e300), np.inf)

            values = {
                "stability": np.where(defined, -1.0, np.inf),
                "gain_margin_upper": d(self.gain_margin_upper_db
                                       - np.asarray(gain_margin_upper_db, float)),
                "gain_margin_lower": d(np.asarray(gain_margin_lower_db, float)
                                       + self.gain_margin_lower_db),
                "phase_margin": d(self.phase_margin_deg - np.asarray(phase_margin_deg, float)),
                "disk_margin": d(self.disk_margin - disk),
                "delay_margin": d(self.delay_margin - np.asarray(delay_margin, float)),
            }
        return MarginDeficits(requirements=self, values=values)


# read back, the input-only ``gain_margin_db`` is the smaller margin (the class attribute was
# the InitVar's default, already captured by the generated __init__)
setattr(MarginRequirements, "gain_margin_db", MarginRequirements.gain_margin_min_db)


@dataclass(frozen=True, eq=False)
class MarginDeficits:
    """Signed deficits of :class:`MarginRequirements` (> 0 or ``inf``: missed).

    Attributes
    ----------
    requirements : MarginRequirements
        What was required.
    values : dict of str to ndarray
        ``stability`` (-1 stable, ``inf`` not), ``gain_margin_upper``, ``gain_margin_lower``
        (dB), ``phase_margin`` (deg), ``disk_margin`` (-), ``delay_margin`` (s).
    """

    requirements: MarginRequirements
    values: dict

    @property
    def required(self) -> dict:
        """The deficits of the requirements that are set (a disk or delay margin of 0 is
        none; stability and the gain and phase margins always are)."""
        r = self.requirements
        skip = {k for k, v in (("disk_margin", r.disk_margin),
                               ("delay_margin", r.delay_margin)) if not v > 0}
        return {k: v for k, v in self.values.items() if k not in skip}

    @property
    def met(self) -> dict:
        """Boolean view: per requirement True where met, and ``ok`` (all met)."""
        out = {k: v <= 0 for k, v in self.values.items()}
        out["ok"] = np.logical_and.reduce(list(out.values()))
        return out
