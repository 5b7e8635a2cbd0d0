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

Fixing the mmap threshold also stops the adaptive trim threshold: glibc
would then give the top of the heap back to the system whenever more than
128 KiB of it is free, and every block of rows of a transform (2 MB) or of
the stress tables fault its pages in again.  Measured at 2048^2 on one
rank: a padded FFT pair 0.40 s with 336 000 page faults a subsurface layer,
0.30 s with the trim threshold at :data:`TRIM_THRESHOLD` (9 700 faults); a
layer 3.0 s -> 2.05 s.  So the trim threshold is fixed too (unless the user
set ``MALLOC_TRIM_THRESHOLD_``): at most that much free heap stays resident.
"""

import ctypes
import ctypes.util
import os

MMAP_THRESHOLD = 4 << 20
TRIM_THRESHOLD = 64 << 20
_M_TRIM_THRESHOLD = -1  # glibc's malloc.h
_M_MMAP_THRESHOLD = -3


def fix_mmap_threshold(environ=os.environ):
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD` and its trim threshold at
    :data:`TRIM_THRESHOLD` (each unless the user set it); what was decided (for
    ``contactpetsc info``)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return "the C library has no mallopt: its default"
    decisions = []
    for name, option, value in (
        ("mmap", _M_MMAP_THRESHOLD, MMAP_THRESHOLD),
        ("trim", _M_TRIM_THRESHOLD, TRIM_THRESHOLD),
    ):
        variable = f"MALLOC_{name.upper()}_THRESHOLD_"
        if variable in environ:
            decisions.append(f"{name} threshold set by the user: {variable}={environ[variable]}")
        elif mallopt(option, value) != 1:
            decisions.append(f"{name} threshold: mallopt refused, the C library's default")
        else:
            decisions.append(
                f"{name} threshold fixed at {value >> 20} MiB (contactpetsc's default)"
            )
    return "; ".join(decisions)


DECISION = fix_mmap_threshold()
