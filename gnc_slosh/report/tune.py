"""The ``gnc-slosh tune`` command: requirements in, verified scheduled controller out.

``gnc-slosh tune VEHICLE --requirements R.toml --out DIR [--time-limit S] [--quiet]`` designs
a structured, gain-scheduled attitude controller for the requirements file
(:mod:`gnc_slosh.description.requirements`) at a set of design times, verifies it at every
trajectory time with the margins engine of ``gnc-slosh margins`` and, with ``times =
"auto"``, adds the worst time of each run of failing times as a design point until the
verification holds, the time limit or ``max_points`` is reached
(:func:`gnc_slosh.tuning.tune`; this module only renders and writes).  It writes

* ``DIR/controller.toml``: the best controller found, read unchanged by ``gnc-slosh margins``;
* ``DIR/report.md``: requirements, design points, achieved margins at every trajectory time,
  the binding requirement and where and by how much the design fails;
* ``DIR/verification.csv``: the per-time table of the report;
* ``DIR/bending_worst_case.json`` (with ``bending_frequency_scales``): the worst case over
  the bending frequency, per requirement the worst margin or band gain, its deficit and the
  scale and time where it occurs.

Exit status 0 when the verification holds at every time, 1 otherwise (one line saying which
requirement fails where and by how much), 2 for an input error.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np

from .. import __version__
from ..description import load_vehicle
from ..description.bundled import resolve
from ..description import Vehicle, dump_controller
from ..description.requirements import TuneRequirements, load_requirements
from ..errors import InputError
from ._atomic import ReportFiles
from ._progress import Progress
from ..tuning import SCALES, UNITS, TuneResult, deficit_text, tune
from ._args import registrar, vehicle_argument, out_option, quiet_option

__all__ = ["register", "write_tune_report", "bending_worst_case"]


def _f(x, fmt=".3g"):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "undefined"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return format(x, fmt)


def _columns(res):
    v = res.verification
    s = v.stack
    cols = {"t [s]": s.times, "stable [-]": s.closed_loop_stable.astype(int),
            "gain_margin_upper [dB]": s.gain_margin_upper_db,
            "gain_margin_lower [dB]": s.gain_margin_lower_db,
            "phase_margin [deg]": s.phase_margin_deg, "delay_margin [s]": s.delay_margin,
            "disk_margin [-]": s.disk_margin,
            "crossover_min [rad/s]": v.crossover[0], "crossover_max [rad/s]": v.crossover[1]}
    for k, g in v.band_gain_db.items():
        cols[f"band_{k}_max_gain [dB]"] = g
    cols["met [-]"] = v.ok.astype(int)
    return cols


def _requirements_md(req):
    m = req.margins
    out = ["## Requirements", "", f"`{req.source}`: {req.name}", "",
           f"* gain margins: upper >= {m.gain_margin_upper_db:g} dB, lower <= "
           f"-{m.gain_margin_lower_db:g} dB; phase margin >= {m.phase_margin_deg:g} deg "
           "(the Nichols exclusion region, a hard constraint of the design)"]
    if m.disk_margin:
        out.append(f"* disk margin >= {m.disk_margin:g}")
    if m.delay_margin:
        out.append(f"* delay margin >= {m.delay_margin * 1e3:g} ms (designed for: the lag side "
                   "of the Nichols region widens to max(PM, omega delay_margin))")
    if req.crossover:
        out.append(f"* every gain crossover in [{req.crossover[0]:g}, {req.crossover[1]:g}] "
                   "rad/s")
    for b in req.gain_bands:
        out.append(f"* gain stabilisation{' (' + b.name + ')' if b.name else ''}: |L| <= "
                   f"{b.max_gain_db:g} dB over [{b.omega_min:g}, {b.omega_max:g}] rad/s")
    h, d = req.hardware, req.design
    out += [f"* structure: PD + {req.structure.sections} second-order section(s), scheduled "
            "linearly in time",
            f"* servo {h.omega:g} rad/s"
            + (f", damping {h.damping_ratio:g}" if h.damping_ratio else
               " (first order)") + f"; delay {h.delay * 1e3:g} ms",
            f"* design margins {d.design_margin_db:g} dB / {d.design_margin_deg:g} deg; design "
            "times " + ("auto" if d.times is None else str(d.times.tolist())), ""]
    return out


def _markdown(res, vehicle, req) -> str:
    v = res.verification
    s = v.stack
    name, k, amount = v.binding()
    n_bad = int((~v.ok).sum())
    out = [f"# gnc-slosh tune: {req.name} on {vehicle.name}", "",
           f"gnc_slosh {__version__}; vehicle `{vehicle.source}`; {len(s)} verification times "
           f"{s.times[0]:g}-{s.times[-1]:g} s; loop broken at delta_tvc; run time "
           f"{res.elapsed_s:.0f} s (design {res.design_s:.0f} s, final verification "
           f"{res.verification_s:.1f} s); stop: {res.stop_reason}.", "",
           "**Verdict: " + _verdict(res, n_bad, len(s), _where(req, v)) + "**", "",
           *([] if res.stop_reason.startswith(v.verdict()) else [v.verdict() + ".", ""]),
           f"Binding requirement: **{name}** at t = {s.times[k]:g} s: "
           f"{deficit_text(name, amount)}.", ""]
    out += _requirements_md(req)
    out += ["## Design points", "", "| t [s] | gamma | loop-constraint violation |",
            "|---|---|---|"]
    for t, g, c in zip(res.design_times, res.gammas, res.constraint_violation):
        out.append(f"| {t:g} | {g:.4g} | {'none' if c <= 0 else _f(c)} |")
    out += ["", "Gamma: worst closed-loop H-infinity norm of the design objective (disk "
            "margin and complementary sensitivity, < 1 meets the disk-margin target). "
            "Violation: largest normalised violation of the hard loop constraints on the "
            "design grid (none: the constraints hold).", "", "## Iterations", "",
            "| # | design points | failing times | binding | at t [s] | deficit |",
            "|---|---|---|---|---|---|"]
    for i, h in enumerate(res.history):
        if h.is_dispersed:
            out.append(f"| {i + 1} | {len(h.design_times)} | 0 | dispersed: "
                       f"{h.dispersed_failing} of {h.dispersed_samples} samples fail | - | - |")
            continue
        out.append(f"| {i + 1} | {len(h.design_times)} | {h.failing} | {h.binding} | "
                   f"{h.binding_time:g} | {_f(h.deficit)} |")
    out += _dispersed_md(res, req)
    out += _bending_md(res, req)
    out += ["", "## Failures", ""]
    if not np.any(~v.ok):
        where = [w for w, bad in (("the bending-frequency scales",
                                   res.bending is not None and not res.bending.ok),
                                  ("the dispersed vehicles",
                                   res.dispersed is not None and not res.dispersed.met)) if bad]
        out += ["None at the nominal trajectory times." + (
            f"  Over {' and '.join(where)}: see above." if where and not res.ok else ""), ""]
    else:
        for key, d in v.deficits.items():
            bad = d > 0
            if bad.any():
                j = int(np.argmax(d))
                unit = UNITS[key.split(':')[0]]
                out.append(f"* {key}: {int(bad.sum())} times ({_span(s.times[bad])}); worst "
                           f"at t = {s.times[j]:g} s, short by {_f(float(d[j]))} {unit}")
        out.append("")
    cols = _columns(res)
    keep = np.ones(len(s), bool)
    title = _where(req)
    if v.continuous is not None:   # every sample is in verification.csv
        keep = np.isin(s.times, v.continuous.base_times) | ~v.ok
        title = (f"{_where(req)} and every failing sample (all {len(s)} samples of the "
                 "continuous verification in verification.csv)")
    out += [f"## Achieved margins at {title}", "",
            "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in zip(*(np.asarray(c)[keep] for c in cols.values())):
        out.append("| " + " | ".join(_f(float(x)) for x in row) + " |")
    out.append("")
    return "\n".join(out)


def _where(req, v=None):
    """Where the verification holds, in words: continuously, or at the grid's times."""
    if v is not None and v.continuous is not None:
        return "every sample and between them (continuous verification)"
    step = req.design.verify_step
    return "every trajectory time" + (f" and every {step:g} s between" if step > 0 else "")


def _verdict(res, n_bad, n, where):
    dv = res.dispersed
    if n_bad:
        return f"requirements violated at {n_bad} of {n} times."
    bw = res.bending
    if bw is not None and not bw.ok:
        return (f"verified at {where}, but NOT over the bending-frequency scales "
                f"{list(bw.scales)}.")
    if dv is None:
        return f"verified at {where}."
    return f"verified at {where}" + (" and over the dispersed vehicles." if dv.met
                                     else ", but NOT over the dispersed vehicles.")


def _dispersed_md(res, req):
    dv = res.dispersed
    if req.dispersions is None:
        return []
    out = ["", "## Dispersed vehicles", "",
           f"Dispersion file `{req.dispersions.path}`."]
    if dv is None:
        return out + ["Not evaluated: the nominal design is not verified at every time.", ""]
    r = dv.result
    out += [f"{r.values.shape[0]} samples ({dv.n} physical) x {r.times.size} times, margin "
            "goals of the requirements at every time (gain bands and crossovers: nominal "
            f"only).  **{dv.k} samples fail**; the goals hold with probability "
            f"{dv.probability:g} at confidence {dv.confidence:g}: "
            f"**{'yes' if dv.met else 'no'}** (order statistics, Hanson & Beard 2010).", ""]
    if res.dispersed_design:
        out += ["Dispersed vehicles that joined the design set:", "",
                "| sample | its worst time [s] | design point [s] |", "|---|---|---|"]
        out += [f"| {s} | {t:g} | {td:g} |" for s, t, td in res.dispersed_design]
        out.append("")
    if dv.k:
        out += ["Worst failing samples:", "", "| sample | t [s] | binding | deficit |",
                "|---|---|---|---|"]
        for s, k in dv.worst(5):
            key = max(dv.deficits, key=lambda q: dv.deficits[q][s, k] / SCALES[q])
            out.append(f"| {s} | {r.times[k]:g} | {key} | "
                       f"{deficit_text(key, float(dv.deficits[key][s, k]))} |")
        out.append("")
    return out


def _bending_md(res, req):
    """The worst case over the bending frequency (with ``bending_frequency_scales`` or
    ``corners``): per requirement the worst value, its deficit, the vehicle and the time."""
    scales, corners = req.design.bending_frequency_scales, req.design.corners
    if not scales and not corners:
        return []

    def fields(c):
        return ", ".join(f"{k} x {x:g}" for k, x in c.items())
    what: list[str] = []
    if scales:
        what.append(f"every bending frequency scaled by {list(scales)}"
                    + ("" if not req.design.bending_corner
                       else ", with " + fields(req.design.bending_corner))
                    + ("" if req.design.robust_bands else " (margins only)"))
    if corners:
        what.append("the corners " + "; ".join(
            f"frequency x {c['scale']:g}" + "".join(f", {k} x {x:g}" for k, x in c.items()
                                                    if k != "scale") for c in corners)
            + " (margins only)")
    text = "; ".join(what)
    out = ["", "## Worst case over the bending frequency", "",
           text[:1].upper() + text[1:]
           + " (robust design models at every design point; these vehicles verified on the "
           "grid of the verification times, the nominal one continuously)."]
    bw = res.bending
    if bw is None:
        return out + ["Not evaluated: the nominal design is not verified.", ""]
    out += [f"**{'Holds' if bw.ok else 'Fails'}** on the scaled vehicles.", "",
            "| requirement | worst value | deficit | vehicle | t [s] |", "|---|---|---|---|---|"]
    for key, r in bw.worst().items():
        if key == "stability":
            value = "unstable" if r["deficit"] > 0 else "stable"
        else:
            value = _f(r.get("value"))
        out.append(f"| {key} | {value} | {deficit_text(key, r['deficit'])} | {r['vehicle']} "
                   f"| {r['time']:g} |")
    return out + [""]


def bending_worst_case(res: TuneResult) -> dict:
    """The worst case over the bending frequency as JSON-ready data.

    Parameters
    ----------
    res : TuneResult
        With ``res.bending`` (the scaled vehicles' verification).

    Returns
    -------
    dict
        ``scales``, ``vehicles`` (their labels), ``ok`` and ``worst``: per requirement
        ``deficit`` (units of ``gnc_slosh.tuning.UNITS``, ``inf`` written as null),
        ``scale``, ``vehicle``, ``time`` (s) and for margins and bands the worst ``value``
        (dB, deg, s or -).
    """
    bw = res.bending
    if bw is None:
        return {}

    def num(x):
        return float(x) if math.isfinite(x) else None
    worst = {k: {q: (x if isinstance(x, str) else num(x)) for q, x in r.items()}
             for k, r in bw.worst().items()}
    return {"scales": list(bw.scales), "vehicles": [bw.label(i) for i in range(len(bw.scales))],
            "ok": bool(bw.ok), "worst": worst}


def _span(t):
    return f"{t.min():g}-{t.max():g} s" if t.size > 1 else f"{t[0]:g} s"


def write_tune_report(res: TuneResult, vehicle: Vehicle, req: TuneRequirements,
                      out_dir: str | Path) -> list[Path]:
    """Write ``controller.toml``, ``report.md`` and ``verification.csv`` (all or none).

    Parameters
    ----------
    res : TuneResult
        From :func:`gnc_slosh.tuning.tune`.
    vehicle : Vehicle
    req : TuneRequirements
    out_dir : str or pathlib.Path
        Output folder (created).

    Returns
    -------
    list of pathlib.Path
    """
    header = [f"Scheduled attitude controller designed by gnc-slosh tune ({__version__})",
              f"for {vehicle.source} with the requirements {req.source};",
              f"verified at {_where(req, res.verification)}: " + (
                  "yes" if not np.any(~res.verification.ok) else "NO, see report.md"),
              *(["over the dispersed vehicles: " + ("yes" if res.dispersed.met else
                                                   "NO, see report.md")]
                if res.dispersed is not None else []),
              *([f"over the bending-frequency scales {list(res.bending.scales)} (grid): "
                 + ("yes" if res.bending.ok else "NO, see report.md")]
                if res.bending is not None else []),
              f"design times (s): {res.design_times.tolist()}",
              f"design-point gammas: {np.round(res.gammas, 4).tolist()}"]
    with ReportFiles(out_dir) as files:
        files.write_text("controller.toml", dump_controller(res.controller, header=header))
        files.write_text("report.md", _markdown(res, vehicle, req))
        if res.bending is not None:
            files.write_text("bending_worst_case.json",
                             json.dumps(bending_worst_case(res), indent=2) + "\n")
        cols = _columns(res)
        with files.open("verification.csv", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for row in zip(*cols.values()):
                w.writerow([f"{float(x):.10g}" for x in row])
    return files.final


def _run(args) -> int:
    if args.time_limit is not None and not (math.isfinite(args.time_limit)
                                            and args.time_limit > 0):
        raise InputError("gnc-slosh tune", "--time-limit", args.time_limit, "must be > 0 s")
    vehicle = load_vehicle(resolve(args.vehicle, "vehicle"))
    req = load_requirements(resolve(args.requirements, "requirements"))
    limit = req.design.max_points + 2
    progress = Progress(limit, quiet=args.quiet)

    def step(label):
        if progress.done < progress.total - 1:
            progress.step(label)

    res = tune(vehicle, req, time_limit=args.time_limit, progress=step)
    paths = write_tune_report(res, vehicle, req, args.out)
    progress.close()
    v = res.verification
    name, k, amount = v.binding()
    times = np.asarray(v.stack.times if v.stack.times is not None else np.arange(len(v.stack)))
    where = f"t = {times[k]:g} s"
    files = ", ".join(str(p) for p in paths)
    if res.ok:
        print(f"tune {req.name} on {vehicle.name}: verified at {_where(req, v)} with "
              f"{res.design_times.size} design points in {res.elapsed_s:.0f} s; wrote {files}")
        return 0
    if not np.any(~v.ok) and res.bending is not None and not res.bending.ok:
        print(f"tune {req.name} on {vehicle.name}: verified at every nominal trajectory time "
              f"but NOT over the bending-frequency scales ({res.stop_reason.lstrip('; ')}); "
              f"best design written: {files}")
        return 1
    if not np.any(~v.ok):
        print(f"tune {req.name} on {vehicle.name}: verified at every nominal trajectory time "
              f"but NOT over the dispersed vehicles ({res.stop_reason.lstrip('; ')}); best "
              f"design written: {files}")
        return 1
    print(f"tune {req.name} on {vehicle.name}: NOT verified at {int((~v.ok).sum())} of "
          f"{len(v.stack)} {'samples' if v.continuous else 'times'} ({res.stop_reason}); binding {deficit_text(name, amount)} at "
          f"{where}; best design written: {files}")
    return 1


def _arguments(p: argparse.ArgumentParser) -> None:
    vehicle_argument(p, example="expendable")
    p.add_argument("--requirements", required=True,
                   help="requirements TOML file or bundled name (e.g. expendable_requirements)")
    out_option(p, default="tune_report")
    p.add_argument("--time-limit", type=float, default=None,
                   help="wall-clock limit, s (default: the requirements' design.time_limit)")
    quiet_option(p)


register = registrar(
    __name__, "tune", run=_run, arguments=_arguments,
    help="design a scheduled structured H-infinity attitude controller for a "
         "requirements file, verify it at every trajectory time (exit 1 if it fails)",
    description="Design at design points (auto: add the worst failing times), verify "
                "along the whole trajectory, write controller.toml (read by gnc-slosh "
                "margins) and report.md.")
