"""Time a gnc-slosh command on this checkout against an earlier revision, in the same run.

A refactor or a fix must not cost the user speed (issue 24: "none of this slows the bundled
``gnc-slosh margins`` by more than 10 %").  The baseline is a git revision checked out into a
temporary worktree; both run as ``python -m gnc_slosh.cli ...`` with their own sources first on
``PYTHONPATH`` (the same interpreter and installed dependencies), after one warm-up run each
(numba caches compiled kernels next to the sources, so the warm-up compiles each tree once),
then interleaved ``--repeat`` times.  Prints the medians and the ratio baseline / this tree
(> 1: this tree is faster) as ``NN.NNx``.

Usage::

    python benchmarks/bench_revision.py --rev HEAD~1 -- margins demonstrator \\
        --controller demonstrator_hinf_controller --quiet

The command's ``--out`` is added (a temporary folder per run).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(tree: Path, cmd: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree))
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "gnc_slosh.cli", *cmd, "--out", out],
                           cwd=out, env=env, capture_output=True, text=True)
        dt = time.perf_counter() - t0
    if p.returncode not in (0, 1):          # 1: a requirement violated, still a full run
        raise SystemExit(f"{tree}: {' '.join(cmd)} exited {p.returncode}:\n{p.stderr[-2000:]}")
    return dt


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", default="HEAD~1", help="baseline git revision (default HEAD~1)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("cmd", nargs=argparse.REMAINDER, help="the gnc-slosh command after --")
    a = ap.parse_args(argv)
    cmd = [c for c in a.cmd if c != "--"] or ["margins", "demonstrator", "--controller",
                                               "demonstrator_hinf_controller", "--quiet"]
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base),
                        a.rev], check=True)
        try:
            _run(base, cmd)
            _run(ROOT, cmd)
            tb, tn = [], []
            for _ in range(a.repeat):
                tb.append(_run(base, cmd))
                tn.append(_run(ROOT, cmd))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                           check=False)
    mb, mn = statistics.median(tb), statistics.median(tn)
    print(f"gnc-slosh {' '.join(cmd)}")
    print(f"baseline {a.rev}: median {mb:.2f} s of {[round(x, 2) for x in tb]}")
    print(f"this tree:        median {mn:.2f} s of {[round(x, 2) for x in tn]}")
    print(f"ratio baseline / this tree: {mb / mn:.2f}x")
    return mb / mn


if __name__ == "__main__":
    main()
