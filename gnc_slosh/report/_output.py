"""Output paths of the commands, checked before any work (issue 30).

Every option of a sub-command that names an output (``--out DIR``, ``properties --csv FILE``)
is declared with :func:`output_option`; :func:`gnc_slosh.cli.main` calls
:func:`check_outputs` on the parsed arguments before the command runs, so that an unusable
path is a one-line error (exit 2) naming the option and the path at once, not after minutes of
design or sampling.  The check itself is :func:`gnc_slosh._validate.check_output`, which the
report writers and :func:`gnc_slosh.dispersions.run_dispersions` call too (library use).
"""

from __future__ import annotations

import argparse
from typing import Any

from .._validate import check_output

__all__ = ["output_option", "check_outputs"]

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
        An output that cannot be written (:func:`gnc_slosh._validate.check_output`).
    """
    for dest, flag, kind in getattr(args, _OUTPUTS, ()):
        value = getattr(args, dest, None)
        if value is None:
            continue
        check_output(value, kind=kind, option=flag, source=f"gnc-slosh {command}")
