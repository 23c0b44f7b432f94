"""Give freed heap memory back to the operating system (glibc ``malloc_trim``).

A stream that runs for hours allocates and frees numpy arrays for every batch and every
vehicle that joins and leaves. glibc keeps part of the freed memory in its arenas, so the
resident set creeps up (about 1 MB per 10 minutes of sim time for random traffic at
600 vehicles/h each way) although nothing is kept: after ``malloc_trim(0)`` it is back to where
it started (``benchmarks/bench_node.py``). Long-running nodes call :func:`release_free_heap`
now and then. On other C libraries it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import cache
from typing import Any


@cache
def _libc() -> Any:
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        lib = ctypes.CDLL(name)
    except OSError:
        return None
    return lib if hasattr(lib, "malloc_trim") else None


def release_free_heap() -> bool:
    """Return free heap pages to the OS; False where the C library cannot (not glibc)."""
    lib = _libc()
    if lib is None:
        return False
    lib.malloc_trim(0)
    return True
