"""The one scale of gap residuals and tolerances, for every method, check and summary.

Gap residuals ``g = f + u - delta`` are made relative to the largest
displacement ``max |u|`` (mm): a constant offset of the heights (absolute
heights, a measured surface far from zero) moves the approach ``delta``
and ``f`` together and leaves the displacements alone, so neither the
iterations nor the checks depend on it.  Below the rounding of ``f + u -
delta`` itself (a few ulps of its largest terms, :func:`rounding_floor`) no
residual can be measured: there the floor, not ``rtol``, is the tolerance.
Not PETSc; collective where it says so.
"""

import numpy as np
from mpi4py import MPI

# the rounding of a gap residual f + u - delta, relative to its largest terms (a few ulps of each)
ROUNDING = 16 * np.finfo(float).eps


def largest_magnitude(comm, values):
    """``max |values|`` over all ranks (0 for none). Collective."""
    local = max(float(np.max(values, initial=0.0)), -float(np.min(values, initial=0.0)))
    return comm.allreduce(local, op=MPI.MAX)


def gap_scale(comm, displacement):
    """The scale of gap residuals: the largest displacement ``max |u|`` over all ranks, mm.
    Collective."""
    return largest_magnitude(comm, displacement)


def rounding_floor(gap_magnitude, scale):
    """The smallest gap residual that can be measured, mm: the rounding of ``f + u - delta`` with
    ``max |f|`` = ``gap_magnitude`` and ``max |u|`` = ``scale``."""
    return ROUNDING * (gap_magnitude + scale)


def tolerance(rtol, scale, gap_magnitude):
    """A gap tolerance ``rtol`` relative to ``scale``, never below the rounding floor, mm."""
    return max(rtol * scale, rounding_floor(gap_magnitude, scale))
