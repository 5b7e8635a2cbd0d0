"""The assembled influence matrix: a PETSc dense matrix, distributed by rows.

The reference operator for small grids: ``(nx ny)^2`` coefficients are
stored, so it serves up to some ten thousand patches.
"""
import numpy as np
from petsc4py import PETSc

from .kernels import offset_table
from .operator import InfluenceOperator


class DenseInfluence(InfluenceOperator):
    """The kernel's matrix assembled as a PETSc ``MATDENSE`` (``MPIDENSE`` under MPI).

    Collective on ``comm`` at construction.  Entry ``(i, j)`` is
    ``kernel(x_j - x_i, y_j - y_i)``, gathered from the same offset table
    that the FFT operator transforms, so the two apply identical
    coefficients.
    """

    name = "dense"

    def __init__(self, grid, comm, kernel):
        super().__init__(grid, comm, kernel)
        self._mat = self._assemble()
        self._x, self._y = self._mat.createVecs()

    def local_rows(self):
        """The locally owned rows of the matrix, shape ``(row_count*ny, nx*ny)``."""
        grid, layout = self.grid, self.layout
        table = offset_table(self.kernel, grid)
        # entry (i, j) takes the offset x_j - x_i: table index j - i + n - 1
        rows_x = np.arange(layout.row_start, layout.row_start + layout.row_count)
        di = np.arange(grid.nx)[None, :] - rows_x[:, None] + grid.nx - 1
        dj = np.arange(grid.ny)[None, :] - np.arange(grid.ny)[:, None] + grid.ny - 1
        block = table[di[:, None, :, None], dj[None, :, None, :]]
        return block.reshape(layout.local_size, grid.size)

    def _assemble(self):
        n_local, n = self.layout.local_size, self.grid.size
        mat = PETSc.Mat().createDense(((n_local, n), (n_local, n)), comm=self.comm)
        mat.setUp()
        mat.getDenseArray()[:, :] = self.local_rows()
        mat.assemble()
        return mat

    def _apply(self, pressure, out):
        self._x.array[:] = pressure.ravel()
        self._mat.mult(self._x, self._y)
        out.ravel()[:] = self._y.array_r

    def petsc_mat(self):
        return self._mat
