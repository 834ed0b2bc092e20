"""Compiling generated C with the system compiler, and calling the controller through ctypes.

Used by ``piezoscan sil``, the tests and the benchmarks; the exported code itself needs only a
C99 compiler and libm.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

STRICT_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
"""The flags the generated code must compile with, warnings as errors."""


class CompileError(RuntimeError):
    """The C compiler is missing or refused the code (one line)."""


def find_compiler() -> str | None:
    """The C compiler: ``$CC`` if set, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def compile_c(sources: list[Path], output: Path, *, shared: bool = False,
              compiler: str | None = None, flags: tuple[str, ...] = STRICT_FLAGS) -> Path:
    """Compile ``sources`` into ``output`` (an executable, or a shared library); return it.

    Raises
    ------
    CompileError
        No compiler was found, or it failed (the message holds its first error line).
    """
    cc = compiler or find_compiler()
    if cc is None:
        raise CompileError("no C compiler found (looked for $CC, cc, gcc, clang on the PATH); "
                           "install one, e.g. gcc, or set CC")
    cmd = [cc, *flags]
    if shared:
        cmd += ["-shared", "-fPIC"]
    cmd += ["-o", str(output), *map(str, sources), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        lines = [ln for ln in (proc.stderr or proc.stdout).splitlines() if ln.strip()]
        first = next((ln for ln in lines if "error" in ln), lines[0] if lines else "")
        raise CompileError(f"{Path(cc).name} failed on {', '.join(s.name for s in sources)}: "
                           f"{first.strip()}")
    return output


_SHIM = """#include <stddef.h>
#include "piezoscan_ctrl.h"

size_t pz_sil_sizeof(void) { return sizeof(pz_ctrl); }

void pz_sil_replay(pz_ctrl *c, long n, const double *x_d, const double *y, double *u_a,
                   double *saturated)
{
    long k;
    for (k = 0; k < n; k++) {
        u_a[k] = pz_step(c, x_d[k], y[k]);
        saturated[k] = (double)pz_saturated(c);
    }
}
"""


_D = ctypes.POINTER(ctypes.c_double)


class CompiledController:
    """The exported controller of ``directory``, compiled as a shared library, in Python.

    Parameters
    ----------
    directory : path
        Where ``export_c`` wrote ``piezoscan_ctrl.h`` and ``piezoscan_ctrl.c``; the library
        and a small shim (``pz_sil_shim.c``: the struct's size and a replay loop) go there too.
    """

    def __init__(self, directory: str | Path, compiler: str | None = None) -> None:
        d = Path(directory)
        shim = d / "pz_sil_shim.c"
        shim.write_text(_SHIM)
        lib_path = compile_c([d / "piezoscan_ctrl.c", shim], d / "libpz_ctrl.so", shared=True,
                             compiler=compiler)
        lib = ctypes.CDLL(str(lib_path.resolve()))
        lib.pz_sil_sizeof.restype = ctypes.c_size_t
        lib.pz_init.argtypes = [ctypes.c_void_p]
        lib.pz_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double]
        lib.pz_step.restype = ctypes.c_double
        lib.pz_get_gains.argtypes = [ctypes.c_void_p, _D]
        lib.pz_set_gains.argtypes = [ctypes.c_void_p, _D]
        lib.pz_saturated.argtypes = [ctypes.c_void_p]
        lib.pz_saturated.restype = ctypes.c_int
        lib.pz_sil_replay.argtypes = [ctypes.c_void_p, ctypes.c_long, _D, _D, _D, _D]
        self.lib = lib
        self._struct = ctypes.create_string_buffer(lib.pz_sil_sizeof())
        self.handle = ctypes.cast(self._struct, ctypes.c_void_p)
        self.init()

    def init(self) -> None:
        """``pz_init``: rest state, gains at their initial values."""
        self.lib.pz_init(self.handle)

    def step(self, x_d: float, y: float) -> float:
        """``pz_step``: the applied voltage (V) for x_d and y (m)."""
        return self.lib.pz_step(self.handle, float(x_d), float(y))

    def saturated(self) -> bool:
        """``pz_saturated`` of the last step."""
        return bool(self.lib.pz_saturated(self.handle))

    def gains(self) -> np.ndarray:
        """``pz_get_gains``: (phi0, phi1, phi2)."""
        phi = np.zeros(3)
        self.lib.pz_get_gains(self.handle, phi.ctypes.data_as(_D))
        return phi

    def set_gains(self, phi) -> None:
        """``pz_set_gains``: warm start from adapted gains."""
        g = np.ascontiguousarray(phi, dtype=float)
        if g.shape != (3,):
            raise ValueError(f"phi must hold 3 gains, got shape {g.shape}")
        self.lib.pz_set_gains(self.handle, g.ctypes.data_as(_D))

    def replay(self, x_d: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``pz_step`` over a record in one C call: (u_a, saturated) per sample."""
        xd = np.ascontiguousarray(x_d, dtype=float)
        ym = np.ascontiguousarray(y, dtype=float)
        if xd.shape != ym.shape or xd.ndim != 1:
            raise ValueError("x_d and y must be 1-D arrays of the same length")
        u_a = np.empty_like(xd)
        sat = np.empty_like(xd)
        self.lib.pz_sil_replay(self.handle, xd.shape[0], xd.ctypes.data_as(_D),
                               ym.ctypes.data_as(_D), u_a.ctypes.data_as(_D),
                               sat.ctypes.data_as(_D))
        return u_a, sat


__all__ = ["CompileError", "CompiledController", "STRICT_FLAGS", "compile_c", "find_compiler"]
