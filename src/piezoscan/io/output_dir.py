"""The folder a command writes to: checked before any work, created when the work is done."""

from __future__ import annotations

import os
from pathlib import Path


def check_output_dir(out: str | Path, error: type[Exception] = ValueError,
                     label: str | None = None) -> Path:
    """``out`` as a Path if it is a folder, or one that can be created there; else ``error``.

    ``label`` names the folder in the message (default ``"output folder <out>"``). The
    message says what is wrong in one line: a file of that name, a parent that is a file, a
    parent that cannot be written into.
    """
    out = Path(out)
    label = label or f"output folder {out}"
    if out.exists() and not out.is_dir():
        raise error(f"{label} exists and is not a folder")
    parent = next((p for p in (out, *out.parents) if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise error(f"cannot create the {label}: {parent} is not a folder")
    if parent is not None and not os.access(parent, os.W_OK | os.X_OK):
        raise error(f"cannot write into {parent} ({label})")
    return out


def make_output_dir(out: str | Path, error: type[Exception] = ValueError,
                    label: str | None = None) -> Path:
    """:func:`check_output_dir`, then create the folder (and its parents); return it."""
    out = check_output_dir(out, error, label)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise error(f"cannot create the {label or f'output folder {out}'}: "
                    f"{exc.strerror or exc}") from None
    return out


__all__ = ["check_output_dir", "make_output_dir"]
