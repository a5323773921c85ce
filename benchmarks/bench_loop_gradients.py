"""Benchmark: the gradients of the tune's loop-shape constraints.

The optimisers of a design point call the loop constraints (:class:`LoopConstraints`) about
2,000 times (H-infinity with the exact penalty) and 300 times (phase 1's smooth maximum).  Both
need one gradient only: the penalty that of the largest violation, phase 1 the softmax-weighted
sum.  Jobs (same run, interleaved, median of ``--repeats``), on the constraints of the
expendable's design point at 30 s (neighbours 20 and 40 s) with the robust design models of
three bending-frequency scales at the corner {damping 0.5, phi 1.2, sigma 1.2} (12 models):

* ``penalty``: ``lc(theta)`` (the gradient at the binding frequency only) against the full
  Jacobian of ``violations(theta, derivative=True)`` and its column (baseline);
* ``smooth max``: ``violations(theta)`` plus ``weighted_gradient(theta, w)`` against
  ``violations(theta, derivative=True)`` and ``dv @ w`` (baseline).

The printed ratio is baseline / gnc_slosh (above 1: faster).  Both give the same gradient
(checked here to 1e-10 relative).

Measured (2-core machine shared with two tunes, 2026-12-25, median of 3): penalty 7.0x,
smooth max 3.7x;
one cold design point of that problem went from 134 s to 75-84 s (the rest is the H-infinity
norm; the optimisers' paths differ by rounding, so point times vary).

Run: ``python benchmarks/bench_loop_gradients.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from gnc_slosh.description import load_vehicle
from gnc_slosh.description.bundled import bundled_path
from gnc_slosh.description.controller import load_controller
from gnc_slosh.description.requirements import load_requirements
from gnc_slosh.tuning.designer import PointDesigner
from gnc_slosh.tuning.start import start_schedule


def _problem():
    vehicle = load_vehicle(bundled_path("expendable", "vehicle"))
    req = load_requirements(bundled_path("expendable_requirements", "requirements"))
    start = bundled_path("expendable_tuned_controller", "controller")
    req = dataclasses.replace(req, design=dataclasses.replace(
        req.design, bending_frequency_scales=(0.85, 1.0, 1.15),
        bending_corner={"damping_ratio": 0.5, "phi_tvc": 1.2, "sigma_imu": 1.2},
        start=start))
    assert load_controller(start).gains is not None
    des = PointDesigner(vehicle, req)
    _, lc, _ = des._problem(30.0, [20.0, 40.0], ())
    return lc, start_schedule(req, vehicle).theta(30.0)


def _time(f, n=20):
    t0 = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t0) / n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    lc, th0 = _problem()
    th = th0 * 1.3   # a violating point: the penalty has a gradient
    v, dv = lc.violations(th, derivative=True)
    i = int(np.argmax(v))
    fin = np.isfinite(v)
    w = np.where(fin, np.exp(3.0 * (np.where(fin, v, 0.0) - np.max(v[fin]))), 0.0)
    w /= w.sum()
    _, g = lc(th)
    assert np.allclose(g, lc.weight * np.real(dv[:, i]), rtol=1e-10,
                       atol=1e-12 * np.abs(g).max())
    assert np.allclose(lc.weighted_gradient(th, w), np.real(dv) @ w, rtol=1e-10,
                       atol=1e-12 * np.abs(np.real(dv) @ w).max())
    print(f"{len(lc._plants)} models, {lc.omega.size} frequencies, {th.size} parameters, "
          f"{v.size} violations")

    def base_penalty():
        v, dv = lc.violations(th, derivative=True)
        return np.real(dv[:, int(np.argmax(v))])

    def base_smooth():
        v, dv = lc.violations(th, derivative=True)
        return np.real(dv) @ w

    def new_smooth():
        lc.violations(th)
        return lc.weighted_gradient(th, w)

    jobs = {"penalty": (base_penalty, lambda: lc(th)), "smooth max": (base_smooth, new_smooth)}
    out = {k: ([], []) for k in jobs}
    for _ in range(args.repeats):
        for k, (b, n) in jobs.items():
            out[k][0].append(_time(b))
            out[k][1].append(_time(n))
    for k, (b, n) in out.items():
        tb, tn = statistics.median(b), statistics.median(n)
        print(f"{k:10s}: baseline {tb * 1e3:7.2f} ms, gnc_slosh {tn * 1e3:7.2f} ms, "
              f"ratio {tb / tn:5.2f}")


if __name__ == "__main__":
    main()
