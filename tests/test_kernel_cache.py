"""The numba cache is dropped when any source of the package changes (not only the caller's)."""

from __future__ import annotations

from piezoscan._kernel_cache import STAMP_NAME, ensure_fresh, source_fingerprint


def _package(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "loop.py").write_text("def run(): pass\n")
    (root / "sub" / "kernel.py").write_text("def step(): return 1\n")
    return root


def _cache_files(root):
    return sorted(p.name for p in root.rglob("*.nb[ic]"))


def test_cache_survives_while_sources_are_unchanged(tmp_path):
    root = _package(tmp_path)
    ensure_fresh(root)  # first run: writes the stamp
    (root / "__pycache__" / "loop.run-1.py311.nbi").write_text("index")
    (root / "sub" / "__pycache__" / "kernel.step-1.py311.1.nbc").write_text("code")
    assert ensure_fresh(root) is False
    assert _cache_files(root) == ["kernel.step-1.py311.1.nbc", "loop.run-1.py311.nbi"]


def test_a_change_in_another_file_drops_every_cached_kernel(tmp_path):
    root = _package(tmp_path)
    ensure_fresh(root)
    (root / "__pycache__" / "loop.run-1.py311.nbi").write_text("index")
    (root / "__pycache__" / "loop.cpython-311.pyc").write_text("bytecode")
    before = source_fingerprint(root)
    # The caller (loop.py) is untouched; only the kernel it inlines changes.
    (root / "sub" / "kernel.py").write_text("def step(): return 2\n")
    assert source_fingerprint(root) != before
    assert ensure_fresh(root) is True
    assert _cache_files(root) == []
    assert (root / "__pycache__" / "loop.cpython-311.pyc").exists()  # bytecode is Python's
    stamp = (root / "__pycache__" / STAMP_NAME).read_text().strip()
    assert stamp == source_fingerprint(root)
