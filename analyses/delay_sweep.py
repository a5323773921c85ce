"""Delay sweep of the bundled controllers: no false instability below the delay limit.

A pure delay does not move the gain crossovers, so a loop that is stable with its controller's
delay ``tau0`` and delay margin ``DM0`` stays stable for every delay below the limit
``tau0 + DM0``, with delay margin ``limit - tau``, and is unstable just above it (Skogestad &
Postlethwaite, *Multivariable Feedback Control*, 2nd ed. 2005, Sec. 2.4.3).  This study checks
the margin engine against that law at every trajectory time of each bundled controller
(issue 24): delays from 0 to 0.95 of the limit of each time, then 0.1 % above it.

Run: ``python analyses/delay_sweep.py [OUT_DIR]``; writes ``delay_sweep.csv`` and
``delay_sweep.md`` and returns the summary.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from gnc_slosh import load_vehicle
from gnc_slosh.analysis.loop import stacked_loop_margins
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.controller import load_controller
from gnc_slosh.models import pitch_plane_models
from gnc_slosh.properties import frozen_time_properties

#: (vehicle, controller) pairs swept by default: the bundled scheduled designs.
CASES = (("demonstrator", "demonstrator_hinf_controller"),
         ("expendable", "expendable_tuned_controller"))
DM_TOL = 1e-9          # s, delay margin against the law


def sweep(vehicle: str, controller: str, *, fractions=np.linspace(0.0, 0.95, 20),
          every: int = 1, controller_path: str | Path | None = None) -> dict:
    """Sweep one controller; counts of violations of the delay law.

    Parameters
    ----------
    vehicle, controller : str
        Bundled names (``controller_path`` overrides the controller's file).
    fractions : sequence of float
        Delays as fractions of each time's limit ``tau0 + DM0``.
    every : int
        Use every ``every``-th trajectory time.

    Returns
    -------
    dict
        ``times`` swept, ``unstable_at_tau0`` (times excluded: unstable with the file's own
        delay), ``false_unstable`` (loops called unstable below the limit), ``dm_errors``
        (largest ``|DM - (limit - tau)|``, s), ``missed_unstable`` (loops called stable
        0.1 % above the limit), ``undetermined``.
    """
    v = load_vehicle(bundled_path(vehicle, "vehicle"))
    c = load_controller(controller_path or bundled_path(controller, "controller"))
    t = np.asarray(v.trajectory.t, float)[::every]
    loop = pitch_plane_models(frozen_time_properties(v, t)).loop(c)
    base = stacked_loop_margins(loop, keep_response=False)
    ok = np.asarray(base.closed_loop_stable, bool)
    limit = c.delay + np.where(ok, base.delay_margin, np.nan)
    k = np.flatnonzero(ok & np.isfinite(limit))
    sub = loop
    false_unstable, undetermined, dm_err = 0, 0, 0.0
    for f in fractions:
        tau = np.full(len(loop), c.delay)
        tau[k] = f * limit[k]
        m = stacked_loop_margins(dataclasses.replace(sub, delay=tau), keep_response=False)
        st = np.asarray(m.closed_loop_stable, bool)[k]
        false_unstable += int((~st).sum())
        if m.stability_determined is not None:
            undetermined += int((~np.asarray(m.stability_determined, bool)[k]).sum())
        err = np.abs(m.delay_margin[k] - (limit[k] - tau[k]))
        dm_err = max(dm_err, float(np.nanmax(np.where(st, err, 0.0), initial=0.0)))
    tau = np.full(len(loop), c.delay)
    tau[k] = limit[k] * 1.001
    m = stacked_loop_margins(dataclasses.replace(sub, delay=tau), keep_response=False)
    missed = int(np.asarray(m.closed_loop_stable, bool)[k].sum())
    return dict(vehicle=vehicle, controller=controller, times=int(t.size),
                unstable_at_tau0=int((~ok).sum()), fractions=len(fractions),
                false_unstable=false_unstable, undetermined=undetermined,
                dm_errors=dm_err, missed_unstable=missed,
                limit_min_s=float(np.nanmin(limit[k])), limit_max_s=float(np.nanmax(limit[k])))


def main(output_dir: str | Path = "out/delay_sweep", *, cases=CASES, every: int = 1,
         fractions=np.linspace(0.0, 0.95, 20)) -> list[dict]:
    """Sweep every case, write ``delay_sweep.csv`` / ``delay_sweep.md``; the summaries."""
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [sweep(vname, cname, every=every, fractions=fractions) for vname, cname in cases]
    keys = list(rows[0])
    (out / "delay_sweep.csv").write_text(
        ",".join(keys) + "\n" + "".join(",".join(str(r[q]) for q in keys) + "\n" for r in rows))
    md = ["# Delay sweep of the bundled controllers", "",
          "Delays from 0 to 0.95 of each time's limit tau0 + DM0, then 0.1 % above it.", "",
          "| vehicle | controller | times | unstable at tau0 | loops called unstable below "
          "the limit | undetermined | max abs(DM - (limit - tau)) [s] | called stable above "
          "the limit | limit [s] |", "|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['vehicle']} | {r['controller']} | {r['times']} | {r['unstable_at_tau0']} | "
           f"{r['false_unstable']} of {r['fractions'] * (r['times'] - r['unstable_at_tau0'])} | "
           f"{r['undetermined']} | {r['dm_errors']:.1e} | {r['missed_unstable']} | "
           f"{r['limit_min_s']:.4f}-{r['limit_max_s']:.4f} |" for r in rows]
    (out / "delay_sweep.md").write_text("\n".join(md) + "\n")
    return rows


if __name__ == "__main__":
    for row in main(*(sys.argv[1:2] or ["out/delay_sweep"])):
        print(row)
