"""Keep numba's on-disk kernel cache consistent with the package's sources.

Numba caches each ``cache=True`` function beside its source file and checks only that file
when it loads the cache. Our loops inline kernels from other modules (the actuator, the stage,
the controllers), so a change in ``hysteresis.py`` alone would leave the cached ``loop`` kernel
running the old actuator: after an upgrade with pip (which does not remove cache files it did
not install), or while developing. At import, this module fingerprints every source file of the
package and, when the fingerprint differs from the one the cache was built with, deletes the
package's numba cache files so that every kernel is compiled afresh once.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
STAMP_NAME = "piezoscan-kernels.sha256"
CACHE_SUFFIXES = (".nbi", ".nbc")


def source_fingerprint(root: Path = PACKAGE_DIR) -> str:
    """SHA-256 over the relative paths and contents of every ``.py`` file under ``root``."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def cache_dirs(root: Path = PACKAGE_DIR) -> list[Path]:
    """The ``__pycache__`` folders of the package, where numba writes its cache files."""
    return sorted(p for p in root.rglob("__pycache__") if p.is_dir())


def ensure_fresh(root: Path = PACKAGE_DIR) -> bool:
    """Delete stale numba cache files under ``root``; return True if any were deleted.

    Does nothing (and never raises) when the package folder is not writable: numba then keeps
    its cache in a user folder, which this function does not manage.
    """
    stamp_dir = root / "__pycache__"
    stamp = stamp_dir / STAMP_NAME
    try:
        fingerprint = source_fingerprint(root)
        if stamp.is_file() and stamp.read_text().strip() == fingerprint:
            return False
        removed = False
        for folder in cache_dirs(root):
            for entry in folder.iterdir():
                if entry.suffix in CACHE_SUFFIXES:
                    entry.unlink(missing_ok=True)
                    removed = True
        stamp_dir.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(fingerprint + "\n")
        tmp.replace(stamp)
        return removed
    except OSError:
        return False
