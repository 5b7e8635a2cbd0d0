"""The assembled influence matrix: a PETSc dense matrix, distributed by rows.

The reference operator for small grids: ``(nx ny)^2`` coefficients are
stored, so it serves up to some ten thousand patches.  The rows are numpy
(``local_rows``); the PETSc matrix that holds them is the glue's
(:class:`contactpetsc.influence.petsc.DenseProduct`).
"""

import numpy as np

from .kernels import offset_table
from .operator import InfluenceOperator


class AssembledMatrix:
    """Mixin for an :class:`InfluenceOperator` whose ``local_rows()`` are held in a PETSc dense
    matrix.

    ``_assemble`` (collective) builds the ``MATDENSE`` (``MPIDENSE`` under
    MPI) from the rows; ``_apply`` and ``petsc_mat`` use it.
    """

    def _assemble(self):
        from .petsc import DenseProduct

        self._product = DenseProduct(
            self.local_rows(), self.layout.local_size, self.grid.size, self.comm
        )

    def _apply(self, pressure, out):
        self._product(pressure, out)

    def petsc_mat(self):
        return self._product.mat


class DenseInfluence(AssembledMatrix, InfluenceOperator):
    """The kernel's matrix assembled as a PETSc ``MATDENSE`` (``MPIDENSE`` under MPI).

    Collective on ``comm`` at construction.  Entry ``(i, j)`` is
    ``kernel(x_j - x_i, y_j - y_i, A_j, B_j)``.  On a uniform grid it is
    gathered from the same offset table that the FFT operator transforms, so
    the two apply identical coefficients; on a graded grid every entry is
    evaluated with the source patch's own sides.
    """

    name = "dense"

    def __init__(self, grid, comm, kernel):
        super().__init__(grid, comm, kernel)
        self._assemble()

    def local_rows(self):
        """The locally owned rows of the matrix, shape ``(row_count*ny, nx*ny)``."""
        grid, layout = self.grid, self.layout
        if not grid.is_uniform:
            return self._graded_rows()
        table = offset_table(self.kernel, grid)
        # entry (i, j) takes the offset x_j - x_i: table index j - i + n - 1
        rows_x = np.arange(layout.row_start, layout.row_start + layout.row_count)
        di = np.arange(grid.nx)[None, :] - rows_x[:, None] + grid.nx - 1
        dj = np.arange(grid.ny)[None, :] - np.arange(grid.ny)[:, None] + grid.ny - 1
        block = table[di[:, None, :, None], dj[None, :, None, :]]
        return block.reshape(layout.local_size, grid.size)

    def _graded_rows(self):
        grid, layout = self.grid, self.layout
        offset_x = grid.x[None, :] - layout.local_x()[:, None]
        offset_y = grid.y[None, :] - grid.y[:, None]
        block = self.kernel(
            offset_x[:, None, :, None],
            offset_y[None, :, None, :],
            0.5 * grid.sides_x[None, None, :, None],
            0.5 * grid.sides_y[None, None, None, :],
        )
        return block.reshape(layout.local_size, grid.size)


class FoldedDenseInfluence(DenseInfluence):
    """The dense operator on the reduced unknowns of a symmetric scene
    (:mod:`contactpetsc.symmetry`).

    Row ``i`` (a reduced patch) and column ``j`` hold the displacement at
    patch ``i`` from a unit pressure on reduced patch ``j`` and on its
    mirror images.  Collective at construction.
    """

    name = "dense-symmetric"

    def __init__(self, reduction, comm, kernel):
        self.reduction = reduction
        super().__init__(reduction.grid, comm, kernel)

    def local_rows(self):
        full, layout = self.reduction.full, self.layout
        table = offset_table(self.kernel, full)
        rows_x = np.arange(layout.row_start, layout.row_start + layout.row_count)
        rows_y = np.arange(self.grid.ny)
        # field points: the reduced rows; sources: every patch of the full blanket
        di = np.arange(full.nx)[None, :] - rows_x[:, None] + full.nx - 1
        dj = np.arange(full.ny)[None, :] - rows_y[:, None] + full.ny - 1
        block = table[di[:, None, :, None], dj[None, :, None, :]]
        return self.reduction.fold_columns(block).reshape(layout.local_size, self.grid.size)

    def load_factors(self):
        """The patch area times the number of images: the force of a reduced unknown."""
        return self.reduction.multiplicity()[self.layout.rows] * self.grid.patch_area
