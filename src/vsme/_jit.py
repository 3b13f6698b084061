"""numba set-up shared by every kernel module: one on-disk cache per version of the kernels.

numba's own cache is keyed by the source file of each compiled function, so a cached
engine would keep calling a stale copy of a kernel it inlined from another file
(``step``, the plant kernels, the packed-parameter slots) after that file changed.
Here the cache directory is named after a hash of every kernel source (and the
numba and vsme versions): any change to any of them starts a fresh cache. Import
this module before ``numba.njit(cache=True)`` is applied; a ``NUMBA_CACHE_DIR`` set by
the user wins.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

from ._version import __version__

__all__ = ["KERNEL_SOURCES", "cache_dir", "kernels_cached"]

#: The modules whose code (or constants) ends up in compiled kernels, relative to the package.
KERNEL_SOURCES: tuple[str, ...] = (
    "_jit.py",
    "_simd.py",
    "plant/kernels.py",
    "runtime/kernel.py",
    "runtime/params.py",
    "runtime/reference.py",
    "simulate/kernel.py",
    "simulate/lanes.py",
    "simulate/loop.py",
    "simulate/packing.py",
    "simulate/rng.py",
    "simulate/rng_kernels.py",
    "simulate/status.py",
)


def _digest() -> str:
    h = hashlib.sha256(f"{__version__} {numba.__version__}".encode())
    root = Path(__file__).resolve().parent
    for rel in KERNEL_SOURCES:
        h.update(rel.encode())
        h.update((root / rel).read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """The on-disk cache of the compiled kernels of this source tree."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vsme"
    return base / f"numba-{_digest()}"


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds compiled kernels (index files) already: False on
    the first run of a source tree, which compiles them (:func:`vsme._progress.announce_compilation`)."""
    d = Path(numba.config.CACHE_DIR or cache_dir())  # type: ignore[attr-defined]
    try:
        return d.is_dir() and any(p.suffix == ".nbi" for p in d.rglob("*.nbi"))
    except OSError:
        return False


if "NUMBA_CACHE_DIR" not in os.environ:
    numba.config.CACHE_DIR = str(cache_dir())  # type: ignore[attr-defined]
