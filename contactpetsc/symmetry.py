"""Symmetry reduction: a scene symmetric about its blanket's centre lines solves on a half or a
quarter.

The paper notes that symmetry reduces the unknowns.  When the gap is even
about the blanket's centre line in x and/or y (checked on the patch
centres), the kernel is even (frictionless, or ``K2 = 0``) and the blanket
is uniform, the pressure is even too: only the patches of one half (or
quarter) are unknowns, and the influence of a patch includes that of its
mirror images ("folding" the matrix's columns).  The reduced problem is
solved with the dense operator (for the FFT operator the full problem costs
the same transforms), and the fields are unfolded onto the whole blanket
for the output.  ``solver.symmetry = "none"`` turns it off.
"""

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .geometry import gap_on_layout
from .grid import Grid, RowLayout

# relative tolerance of the symmetry test on the gap
TOLERANCE = 1e-12


def mirror_axes(full_gap):
    """The axes (``"x"``, ``"y"``) about whose centre line the global gap is even."""
    scale = float(np.max(np.abs(full_gap), initial=0.0)) or 1.0
    axes = []
    if np.allclose(full_gap, full_gap[::-1, :], rtol=0.0, atol=TOLERANCE * scale):
        axes.append("x")
    if np.allclose(full_gap, full_gap[:, ::-1], rtol=0.0, atol=TOLERANCE * scale):
        axes.append("y")
    return tuple(axes)


@dataclass(frozen=True)
class Reduction:
    """The half or quarter of a uniform blanket that carries the unknowns."""

    full: Grid
    axes: tuple

    @cached_property
    def grid(self):
        full = self.full
        nx = math.ceil(full.nx / 2) if "x" in self.axes else full.nx
        ny = math.ceil(full.ny / 2) if "y" in self.axes else full.ny
        size_x, size_y = nx * full.patch_size_x, ny * full.patch_size_y
        return Grid(
            nx, ny, size_x, size_y, full.x_edges[0] + 0.5 * size_x, full.y_edges[0] + 0.5 * size_y
        )

    def multiplicity(self):
        """Images of each reduced patch (itself included): 1, 2 or 4, shape ``(nx_r, ny_r)``."""
        full, grid = self.full, self.grid
        count_x = np.ones(grid.nx)
        count_y = np.ones(grid.ny)
        if "x" in self.axes:
            count_x[:] = 2.0
            if full.nx % 2:
                count_x[-1] = 1.0  # the middle row is its own mirror
        if "y" in self.axes:
            count_y[:] = 2.0
            if full.ny % 2:
                count_y[-1] = 1.0
        return count_x[:, None] * count_y[None, :]

    def fold_columns(self, block):
        """Sum the columns of ``block`` (..., nx, ny) over the mirror images: (..., nx_r, ny_r)."""
        full, grid = self.full, self.grid
        if "x" in self.axes:
            folded = block[..., : grid.nx, :] + block[..., ::-1, :][..., : grid.nx, :]
            if full.nx % 2:
                folded[..., -1, :] = block[..., grid.nx - 1, :]
            block = folded
        if "y" in self.axes:
            folded = block[..., : grid.ny] + block[..., ::-1][..., : grid.ny]
            if full.ny % 2:
                folded[..., -1] = block[..., grid.ny - 1]
            block = folded
        return block

    def restrict(self, full_field):
        """The reduced part of a global field."""
        return np.ascontiguousarray(full_field[: self.grid.nx, : self.grid.ny])

    def unfold(self, reduced):
        """The global field from the reduced one (leading axes ``(nx_r, ny_r)``)."""
        full = self.full
        i = np.arange(full.nx)
        j = np.arange(full.ny)
        if "x" in self.axes:
            i = np.minimum(i, full.nx - 1 - i)
        if "y" in self.axes:
            j = np.minimum(j, full.ny - 1 - j)
        return reduced[i[:, None], j[None, :]]


def global_gap(geometry, grid):
    """The initial gap on the whole blanket, on this process (small grids only)."""
    return gap_on_layout(geometry, RowLayout(grid, 0, 1))
