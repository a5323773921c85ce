"""Dispersions: what the progress granularity costs (issue 30).

A dispersion run evaluates its chunks (``--chunk-size``, the unit of the files a rerun resumes
from) in tasks of :func:`gnc_slosh.dispersions.engine.block_size` samples, and its progress bar
ticks when a task is finished.  This script times the same run of the bundled demonstrator
(H-infinity controller, bundled dispersion file, every trajectory time) three ways in the same
process, interleaved, median of ``--repeats``:

- baseline: tasks of a whole chunk (16 samples; the bar ticked per chunk before issue 30);
- gnc_slosh: tasks of ``block_size`` samples (5 for the demonstrator's 111 times);
- per sample: tasks of one sample (a tick per sample; the margin engine's numpy scan).

and prints the ratios to the baseline, in this process (``--workers 0``) and on an embedded
Dask cluster (``--workers 2``, cluster start-up included).  It checks that the three give the
same margins.

Run: ``python benchmarks/bench_dispersion_progress.py [--samples N] [--workers K] [--repeats R]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import gnc_slosh.dispersions.engine as eng
from gnc_slosh import load_vehicle
from gnc_slosh.description.controller import load_controller
from gnc_slosh.dispersions import load_dispersions

ROOT = Path(__file__).resolve().parents[1]
VEH = ROOT / "vehicles"

#: TASK_LOOPS of each variant: whole chunks, the default, one sample per task.
VARIANTS = {"baseline (chunk tasks)": 10 ** 9, "gnc_slosh (block tasks)": eng.TASK_LOOPS,
            "per-sample tasks": 1}


def measure(samples: int = 32, workers: int = 0, repeats: int = 3
            ) -> dict[str, tuple[float, float]]:
    """Median seconds and the largest disk-margin difference to the baseline per variant."""
    v = load_vehicle(VEH / "demonstrator.toml")
    c = load_controller(VEH / "demonstrator_hinf_controller.toml")
    spec = load_dispersions(VEH / "demonstrator_dispersions.toml")
    default = eng.TASK_LOOPS
    eng.run_dispersions(v, c, spec, samples=4, n_workers=0, chunk_size=4)   # warm-up: compile
    eng.run_dispersions(v, c, spec, samples=1, n_workers=0, chunk_size=1)
    times: dict[str, list[float]] = {k: [] for k in VARIANTS}
    results = {}
    try:
        for _ in range(repeats):
            for name, loops in VARIANTS.items():
                eng.TASK_LOOPS = loops
                t0 = time.perf_counter()
                results[name] = eng.run_dispersions(v, c, spec, samples=samples,
                                                    n_workers=workers, chunk_size=16)
                times[name].append(time.perf_counter() - t0)
    finally:
        eng.TASK_LOOPS = default
    ref = results["baseline (chunk tasks)"]
    return {name: (statistics.median(ts),
                   float(np.nanmax(np.abs(results[name].disk_margin - ref.disk_margin))))
            for name, ts in times.items()}


def figures(quick: bool = True) -> list[dict]:
    """Rows of ``benchmarks/run_all.py`` (quick: 8 samples, in this process, 2 repeats)."""
    m = measure(8 if quick else 32, 0, 2 if quick else 3)
    base = m["baseline (chunk tasks)"][0]
    return [{"job": f"dispersions, {name} vs chunk tasks", "gnc_slosh_s": m[name][0],
             "baseline_s": base, "goal": "block tasks within 1.3x of chunk tasks"}
            for name in ("gnc_slosh (block tasks)", "per-sample tasks")]


def main(samples: int = 32, workers: int = 0, repeats: int = 3) -> None:
    n_t = load_vehicle(VEH / "demonstrator.toml").trajectory.t.size
    print(f"demonstrator, {samples} samples x {n_t} times, chunks of 16, workers {workers}; "
          f"tasks: 16, {eng.block_size(16, n_t)} and 1 samples")
    m = measure(samples, workers, repeats)
    base = m["baseline (chunk tasks)"][0]
    for name, (med, diff) in m.items():
        print(f"{name:26s} {med:7.2f} s  ratio to baseline {med / base:5.2f}  "
              f"max |disk margin difference| {diff:.1e}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    main(a.samples, a.workers, a.repeats)
