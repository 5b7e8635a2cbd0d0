"""Large arrays straight from (and back to) the operating system.

glibc's ``malloc`` serves a request above its mmap threshold with its own
``mmap`` and returns it with ``munmap`` on ``free``; below it, from the heap,
which seldom shrinks.  By default the threshold adapts: every freed mmap'ed
block raises it to that block's size (up to 32 MiB), after which the solver's
field-sized temporaries (a few MB to tens of MB a rank) come from the heap
and stay resident after they are freed.  Measured here at 2048^2 on 2 ranks:
347 MB peak a rank with the adaptive threshold, 325 MB with it fixed at
4 MiB, at the same speed (the per-block temporaries of the transforms, 2 MB,
stay on the heap and are reused).  So the threshold is fixed at
:data:`MMAP_THRESHOLD` when the module is imported (first, by
``contactpetsc/__init__.py``), unless the user set ``MALLOC_MMAP_THRESHOLD_``
(then glibc already uses theirs) or the C library is not glibc.
"""
import ctypes
import ctypes.util
import os

MMAP_THRESHOLD = 4 << 20
_M_MMAP_THRESHOLD = -3  # glibc's malloc.h


def fix_mmap_threshold(environ=os.environ):
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD`; what was decided (for ``contactpetsc info``)."""
    if "MALLOC_MMAP_THRESHOLD_" in environ:
        return f"set by the user: MALLOC_MMAP_THRESHOLD_={environ['MALLOC_MMAP_THRESHOLD_']}"
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return "the C library has no mallopt: its default"
    if mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) != 1:
        return "mallopt refused: the C library's default"
    return f"mmap threshold fixed at {MMAP_THRESHOLD >> 20} MiB (contactpetsc's default)"


DECISION = fix_mmap_threshold()
