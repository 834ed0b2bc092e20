"""NPZ archives as named columns: every failure of a corrupt file is one ``ValueError`` line.

A truncated or empty file, a single NPY array saved under ``.npz``, a member that cannot be
read, an array that is not one column of real numbers: each is refused naming the file, where
``numpy.load`` would raise ``BadZipFile``, ``EOFError``, ``TypeError`` and others.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def one_line(exc: BaseException) -> str:
    """An exception as one line: its type and its message with the white space folded."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def npz_arrays(path: Path) -> dict[str, np.ndarray]:
    """Every array of an NPZ archive, or a one-line ``ValueError`` for a file that is not one."""
    try:
        z = np.load(path, allow_pickle=False)
    except Exception as exc:  # BadZipFile, EOFError, OSError, ValueError, ...
        raise ValueError(f"data file {path.name!r} is not a readable NPZ archive "
                         f"({one_line(exc)})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise ValueError(f"data file {path.name!r} holds a single NPY array, not an NPZ archive "
                         "of named arrays (write it with numpy.savez(path, t=..., u=..., x=...))")
    with z:
        try:
            return {k: z[k] for k in z.files}
        except Exception as exc:  # a truncated or corrupt member
            raise ValueError(f"data file {path.name!r}: an array cannot be read "
                             f"({one_line(exc)})") from None


def column_array(path: Path, key: str, a: np.ndarray) -> np.ndarray:
    """Array ``key`` as one column of floats, or ``ValueError`` naming what it holds."""
    if not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise ValueError(f"{path.name}: array {key!r} holds {a.dtype} values, not real numbers")
    if sum(s > 1 for s in a.shape) > 1:
        raise ValueError(f"{path.name}: array {key!r} has shape {a.shape}, not one column")
    return np.asarray(a, dtype=float).ravel()
