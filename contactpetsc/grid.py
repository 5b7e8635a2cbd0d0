"""The blanket of patches and its distribution over MPI ranks.

The blanket is the rectangle ``size_x * size_y`` (the paper's ``2NA * 2LB``)
divided into ``nx * ny`` patches of ``2A * 2B``.  Fields on it are numpy
arrays of shape ``(nx, ny)``, C-ordered: axis 0 is x, axis 1 is y, so the
global index of patch ``(i, j)`` is ``i * ny + j``.

Under MPI the blanket is split into slabs of whole x-rows, with the block
distribution that mpi4py-fft uses for its first (y-aligned) pencil, so the
PETSc vector layout, the dense matrix rows and the FFT input all coincide and
no data is moved between them.
"""
from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Grid:
    """A uniform blanket of rectangular patches (lengths in mm).

    Parameters
    ----------
    nx, ny : int
        Number of patches along x and y.
    size_x, size_y : float
        Side lengths of the blanket (``2 N A`` and ``2 L B``), mm.
    centre_x, centre_y : float
        Position of the blanket's centre, mm.
    """

    nx: int
    ny: int
    size_x: float
    size_y: float
    centre_x: float = 0.0
    centre_y: float = 0.0

    @property
    def shape(self):
        return (self.nx, self.ny)

    @property
    def size(self):
        return self.nx * self.ny

    @property
    def patch_size_x(self):
        """Patch side ``2A`` along x, mm."""
        return self.size_x / self.nx

    @property
    def patch_size_y(self):
        """Patch side ``2B`` along y, mm."""
        return self.size_y / self.ny

    @property
    def half_x(self):
        """Half side ``A`` of a patch, mm."""
        return 0.5 * self.patch_size_x

    @property
    def half_y(self):
        """Half side ``B`` of a patch, mm."""
        return 0.5 * self.patch_size_y

    @property
    def patch_area(self):
        """Patch area ``S = 4AB``, mm^2."""
        return self.patch_size_x * self.patch_size_y

    @cached_property
    def x(self):
        """x of the patch centres, shape ``(nx,)``, mm."""
        return self.centre_x + (np.arange(self.nx) + 0.5 - 0.5 * self.nx) * self.patch_size_x

    @cached_property
    def y(self):
        """y of the patch centres, shape ``(ny,)``, mm."""
        return self.centre_y + (np.arange(self.ny) + 0.5 - 0.5 * self.ny) * self.patch_size_y

    @cached_property
    def x_edges(self):
        """x of the patch boundaries, shape ``(nx + 1,)``, mm."""
        return self.centre_x + (np.arange(self.nx + 1) - 0.5 * self.nx) * self.patch_size_x

    @cached_property
    def y_edges(self):
        """y of the patch boundaries, shape ``(ny + 1,)``, mm."""
        return self.centre_y + (np.arange(self.ny + 1) - 0.5 * self.ny) * self.patch_size_y


def block_distribution(count, size, rank):
    """``(start, length)`` of block ``rank`` of ``count`` items over ``size`` ranks.

    The first ``count % size`` ranks get one item more; this is the rule of
    mpi4py-fft's ``Pencil`` (checked when the FFT operator is built).
    """
    base, extra = divmod(count, size)
    length = base + (1 if rank < extra else 0)
    start = rank * base + min(rank, extra)
    return start, length


@dataclass(frozen=True)
class RowLayout:
    """The x-rows of a grid that one rank owns.

    Not collective: every rank computes every rank's block from ``size``.
    """

    grid: Grid
    rank: int
    size: int

    @classmethod
    def for_comm(cls, grid, comm):
        return cls(grid, comm.Get_rank(), comm.Get_size())

    @property
    def row_start(self):
        return block_distribution(self.grid.nx, self.size, self.rank)[0]

    @property
    def row_count(self):
        return block_distribution(self.grid.nx, self.size, self.rank)[1]

    @property
    def local_shape(self):
        return (self.row_count, self.grid.ny)

    @property
    def local_size(self):
        return self.row_count * self.grid.ny

    @property
    def rows(self):
        return slice(self.row_start, self.row_start + self.row_count)

    def counts(self):
        """Number of values each rank owns (for ``Gatherv``)."""
        return [block_distribution(self.grid.nx, self.size, r)[1] * self.grid.ny
                for r in range(self.size)]

    def local_x(self):
        """x of the locally owned patch centres, shape ``(row_count,)``."""
        return self.grid.x[self.rows]
