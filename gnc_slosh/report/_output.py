"""Output paths of the commands, checked before any work (issue 30).

Every option of a sub-command that names an output (``--out DIR``, ``properties --csv FILE``)
is declared with :func:`output_option`; :func:`gnc_slosh.cli.main` calls
:func:`check_outputs` on the parsed arguments before the command runs, so that an unusable
path is a one-line error (exit 2) naming the option and the path at once, not after minutes of
design or sampling.  The report writers call :func:`check_output_folder` too (library use).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = ["output_option", "check_outputs", "check_output_folder", "check_output_file"]

#: Attribute of the parsed arguments listing the output options: (dest, flag, kind).
_OUTPUTS = "_output_options"


def output_option(parser: argparse.ArgumentParser, flag: str = "--out", *,
                  kind: str = "folder", **kwargs: Any) -> argparse.Action:
    """Add an output option to a sub-command parser and register it for :func:`check_outputs`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    flag : str
        The option, e.g. ``"--out"``.
    kind : {"folder", "file"}
        What the option names.
    **kwargs
        Passed to :meth:`argparse.ArgumentParser.add_argument` (``default``, ``help``).

    Returns
    -------
    argparse.Action
        The added option.
    """
    if kind not in ("folder", "file"):
        raise ValueError(f"output_option: kind = {kind!r}: must be 'folder' or 'file'")
    action = parser.add_argument(flag, **kwargs)
    known = tuple(parser.get_default(_OUTPUTS) or ())
    parser.set_defaults(**{_OUTPUTS: known + ((action.dest, flag, kind),)})
    return action


def check_outputs(args: argparse.Namespace, command: str) -> None:
    """Check every output option of the parsed ``args`` (see :func:`output_option`).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of one sub-command.
    command : str
        The sub-command, named in the error.

    Raises
    ------
    InputError
        An output that cannot be written (:func:`check_output_folder`,
        :func:`check_output_file`).
    """
    for dest, flag, kind in getattr(args, _OUTPUTS, ()):
        value = getattr(args, dest, None)
        if value is None:
            continue
        check = check_output_folder if kind == "folder" else check_output_file
        check(value, option=flag, source=f"gnc-slosh {command}")


def _nearest_existing(path: Path) -> Path:
    p = path
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def _probe(folder: Path, path: Path, option: str, source: str) -> None:
    """Create and remove a file in ``folder`` (permissions, read-only file systems)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".gnc-slosh-probe-", dir=folder)
    except OSError as exc:
        raise InputError(source, option, str(path),
                         f"cannot be written: {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(name)


def check_output_folder(path: str | os.PathLike[str], *, option: str = "out_dir",
                        source: str = "output") -> Path:
    """Check that ``path`` is, or can be created as, a writable folder (nothing is created).

    Parameters
    ----------
    path : str or os.PathLike
        The output folder.
    option : str
        The option or argument that named it (``"--out"``), for the message.
    source : str
        The command or function, for the message.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        ``path`` is a file; a parent of it is a file; the folder (or, when it does not exist
        yet, its nearest existing parent) cannot be written.
    """
    p = Path(path)
    if str(path) == "":
        raise InputError(source, option, str(path), "is empty: give a folder")
    if p.exists() and not p.is_dir():
        raise InputError(source, option, str(p), "is a file, not a folder: give a folder "
                         "(created if missing) or remove the file")
    _check_parents(p.absolute(), p, option, source)
    return p


def _check_parents(folder: Path, shown: Path, option: str, source: str) -> None:
    """The nearest existing folder of ``folder`` is a folder and writable."""
    anc = _nearest_existing(folder)
    if not anc.is_dir():
        raise InputError(source, option, str(shown),
                         f"cannot be created: {anc} is a file, not a folder")
    _probe(anc, shown, option, source)


def check_output_file(path: str | os.PathLike[str], *, option: str = "path",
                      source: str = "output") -> Path:
    """Check that ``path`` can be written as a file (its folder is created if missing).

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    option : str
        The option or argument that named it (``"--csv"``), for the message.
    source : str
        The command or function, for the message.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        ``path`` is a folder, or its folder cannot be created or written
        (:func:`check_output_folder`).
    """
    p = Path(path)
    if str(path) == "":
        raise InputError(source, option, str(path), "is empty: give a file name")
    if p.is_dir():
        raise InputError(source, option, str(p), "is a folder, not a file: give a file name")
    _check_parents(p.absolute().parent, p, option, source)
    return p
