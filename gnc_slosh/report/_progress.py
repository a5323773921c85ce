"""Progress on standard error: a minimal stage bar (only when it is a terminal) and the notice
that a first run compiles the numba kernels."""

from __future__ import annotations

import sys

#: What each job compiles on its first run, and about how long (CPU, measured on the 2-core
#: development machine: dispersions 30 s per process, danger-zone 8 s; README).
_COMPILE = {"dispersions": ("the margin kernels", "about 30 s of CPU"),
            "danger-zone": ("the pole/zero continuation kernel", "about 8 s")}


def compile_notice(job: str, *, workers: int = 0, stream=None) -> bool:
    """Say on standard error that this run compiles numba kernels (none cached).

    Parameters
    ----------
    job : {"dispersions", "danger-zone"}
        The command.
    workers : int
        Local worker processes (each compiles; 0: this process).
    stream : file, optional
        Default ``sys.stderr``.

    Returns
    -------
    bool
        Whether the notice was written (:func:`gnc_slosh._core._jitcache.uncached_kernels`
        found a kernel of ``job`` without cached code).
    """
    from .._core._jitcache import uncached_kernels
    missing = uncached_kernels(job)
    if not missing:
        return False
    what, cost = _COMPILE[job]
    who = "this process" if workers == 0 else f"each of the {workers} worker processes"
    first = ("before the first sample is finished" if job == "dispersions" else
             "before the analysis")
    print(f"gnc-slosh: first run after an install or upgrade: {who} compiles {what} "
          f"({', '.join(missing)}; {cost}) {first}; numba caches them for the next runs",
          file=stream or sys.stderr, flush=True)
    return True


class Progress:
    """Stage-by-stage progress bar; silent when ``quiet`` or standard error is not a terminal."""

    def __init__(self, stages: int, *, quiet: bool = False, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = not quiet and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.total, self.done = stages, 0

    def step(self, label: str) -> None:
        """Mark the next stage as started."""
        if not self.enabled:
            return
        width = 30
        fill = int(width * self.done / self.total)
        self.stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {label:<40}")
        self.stream.flush()
        self.done += 1

    def close(self) -> None:
        if self.enabled:
            self.stream.write(f"\r[{'#' * 30}] done{' ' * 40}\n")
            self.stream.flush()
