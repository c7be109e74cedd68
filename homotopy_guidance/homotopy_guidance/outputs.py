"""Output paths of the tools (bags, reports), checked before the work that makes them starts; the
tools' closing printout."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any


class OutputError(Exception):
    """An output path that cannot be written, with the reason for a person (CLI exit code 2)."""


def check_output_path(path: str | Path, option: str, overwrite: bool = False) -> None:
    """OutputError unless ``path`` can be written.

    It must not exist (unless ``overwrite``; then it must not be a directory), and its nearest
    existing ancestor must be a writable directory (the missing ones are created when writing).
    """
    p = Path(path)
    try:
        if p.exists() or p.is_symlink():
            if not overwrite:
                raise OutputError(f"{option} {p} exists already; not overwriting it")
            if p.is_dir():
                raise OutputError(f"{option} {p} is a directory")
        parent = p.absolute().parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise OutputError(f"{option} {p} cannot be created: {parent} is not a directory")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"{option} {p} cannot be created: {parent} is not writable")
    except OSError as err:
        raise OutputError(f"{option} {p} cannot be created: {err}") from err


def check_report_path(path: str | Path, option: str = "--report") -> None:
    """OutputError unless ``path`` can take a report figure (an existing file is replaced)."""
    from homotopy_core.figures import figure_format_error

    check_output_path(path, option, overwrite=True)
    reason = figure_format_error(path)
    if reason:
        raise OutputError(f"{option}: {reason}")


def print_outcome(summary: dict[str, Any], as_json: bool, print_text: Callable[[dict[str, Any]], None], prog: str,
                  errors: Sequence[str]) -> bool:
    """A tool's summary on stdout (indented JSON, or ``print_text``), then each error on stderr as
    ``<prog>: error: ...``; whether there were errors (the tool's exit code 2)."""
    if as_json:
        print(json.dumps(summary, indent=2))
    else:
        print_text(summary)
    if errors:
        sys.stdout.flush()
        for error in errors:
            print(f"{prog}: error: {error}", file=sys.stderr)
    return bool(errors)
