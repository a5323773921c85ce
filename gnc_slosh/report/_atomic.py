"""Atomic report output: every file under a temporary name, renamed only when all are written.

A run that fails (an error, an interrupt) while writing leaves no half-written report and does
not touch the files of an earlier complete run::

    with ReportFiles(out_dir) as files:
        fig.savefig(files.path("danger_zone.png"), dpi=120)
        files.write_text("report.md", text)
    files.final   # the paths, renamed into place
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

from .._validate import check_output

__all__ = ["ReportFiles"]


class ReportFiles:
    """The files of one report in ``out_dir`` (created), committed together on success.

    :meth:`path` gives the temporary path to write a file to (in the same folder, so the final
    rename is atomic; the extension is kept, so writers that infer the format from it work).
    Leaving the ``with`` block normally renames every file to its name (``os.replace``);
    leaving it with an exception removes the temporaries.
    """

    def __init__(self, out_dir):
        self.dir = check_output(out_dir, option="out_dir", source="report output")
        self.dir.mkdir(parents=True, exist_ok=True)
        self._token = secrets.token_hex(4)
        self._pending: list[tuple[Path, Path]] = []
        self.final: list[Path] = []

    def path(self, name: str) -> Path:
        """Temporary path for the file ``name`` (renamed to ``out_dir/name`` on commit)."""
        tmp = self.dir / f".tmp-{self._token}-{name}"
        self._pending.append((tmp, self.dir / name))
        return tmp

    def write_text(self, name: str, text: str) -> None:
        self.path(name).write_text(text, encoding="utf-8")

    def open(self, name: str, mode: str = "w", **kwargs):
        """``open`` of the temporary file for ``name`` (text, UTF-8 unless given)."""
        if "b" not in mode:
            kwargs.setdefault("encoding", "utf-8")
        return open(self.path(name), mode, **kwargs)

    def commit(self) -> list[Path]:
        for tmp, final in self._pending:
            os.replace(tmp, final)
            self.final.append(final)
        self._pending.clear()
        return self.final

    def discard(self) -> None:
        for tmp, _ in self._pending:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
        self._pending.clear()

    def __enter__(self) -> "ReportFiles":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: object) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
