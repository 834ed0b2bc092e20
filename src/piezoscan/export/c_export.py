"""``export_c``: write the controller, its self-test and a Makefile for a real-time target."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..chain import ControllerChain
from ..control.registry import CONTROLLER_NAMES
from ..loop import LoopConfig
from . import c_selftest
from .c_controller import CONTROLLER_FUNCTIONS, HEADER_NAME, SOURCE_NAME, generate_controller
from .c_source import PRECISIONS

MAKEFILE = """# Build the piezoscan controller's self-test with plain cc: `make selftest`.
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
LDLIBS = -lm

all: pz_selftest

pz_selftest: pz_selftest.c piezoscan_ctrl.c piezoscan_ctrl.h pz_vectors.h
\t$(CC) $(CFLAGS) -o $@ pz_selftest.c piezoscan_ctrl.c $(LDLIBS)

selftest: pz_selftest
\t./pz_selftest

clean:
\trm -f pz_selftest

.PHONY: all selftest clean
"""


class ExportError(ValueError):
    """The configuration cannot be exported, or the folder cannot be written (one line)."""


def _check(config: LoopConfig, precision: str) -> None:
    if precision not in PRECISIONS:
        raise ExportError(f"precision = {precision!r} is not one of 'double', 'float'")
    if config.controller not in CONTROLLER_FUNCTIONS:  # pragma: no cover - registry guard
        raise ExportError(
            f"controller {config.controller!r} has no C implementation; exportable: "
            + ", ".join(CONTROLLER_NAMES)
        )


def _write(out: Path, files: dict[str, str]) -> list[Path]:
    if out.exists() and not out.is_dir():
        raise ExportError(f"output folder {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, text in files.items():
            path = out / name
            path.write_text(text, encoding="utf-8")
            paths.append(path)
    except OSError as exc:
        raise ExportError(f"cannot write to {out}: {exc.strerror or exc}") from None
    return paths


def export_c(
    config: LoopConfig,
    out_dir: str | Path,
    precision: str = "double",
    *,
    desired: np.ndarray | None = None,
    origin: str = "a LoopConfig",
) -> list[Path]:
    """Write the controller side of ``config`` as C99, with its self-test and a Makefile.

    Parameters
    ----------
    config : LoopConfig
        The configuration (its controller, shaper, observer, amplifier and sample rate).
    out_dir : path
        Folder to write to (created if missing).
    precision : {"double", "float"}
        Arithmetic of the generated controller (its interface stays ``double``).
    desired : ndarray, optional
        The scenario's desired displacement (m): the self-test's vectors start with it.
    origin : str
        What the code was generated from (written in its header comment).

    Returns
    -------
    list of Path
        The files written: ``piezoscan_ctrl.h``, ``piezoscan_ctrl.c``, ``pz_vectors.h``,
        ``pz_selftest.c`` and ``Makefile``.

    Raises
    ------
    ExportError
        One line: a precision that is not offered, or a folder that cannot be written.
    """
    _check(config, precision)
    chain = ControllerChain(config)
    code = generate_controller(chain, precision, origin)
    vectors = c_selftest.selftest_vectors(config, desired)
    files = {
        HEADER_NAME: code.header,
        SOURCE_NAME: code.source,
        c_selftest.VECTORS_NAME: c_selftest.vectors_header(
            vectors, c_selftest.tolerance(config, precision)),
        c_selftest.SELFTEST_NAME: c_selftest.selftest_source(),
        "Makefile": MAKEFILE,
    }
    return _write(Path(out_dir), files)


__all__ = ["ExportError", "MAKEFILE", "export_c"]
