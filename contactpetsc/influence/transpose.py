"""Row-slab <-> column-slab redistribution of a distributed 2-D array (mpi4py-fft)."""
import numpy as np


class Transpose:
    """Row-slab <-> column-slab redistribution of an ``(nrows, ncols)`` array (complex by default).

    Collective at construction and in both transfers.  Wraps mpi4py-fft's
    ``Pencil.transfer`` (an ``Alltoallw`` with subarray types); the identity
    on one rank.  ``row_start``/``row_count`` are this rank's rows of the
    row slabs (the block distribution of :class:`~contactpetsc.grid.RowLayout`),
    ``col_start``/``col_count`` its columns of the column slabs.
    """

    def __init__(self, comm, shape, dtype=np.complex128):
        self.shape = tuple(shape)
        if comm.Get_size() == 1:
            self._transfer = None
            self.row_start, self.row_count = 0, shape[0]
            self.col_start, self.col_count = 0, shape[1]
            return
        from mpi4py_fft.pencil import Pencil, Subcomm

        rows = Pencil(Subcomm(comm, [0, 1]), self.shape, axis=1)
        cols = rows.pencil(0)
        self._transfer = rows.transfer(cols, dtype)
        self.row_start, self.row_count = rows.substart[0], rows.subshape[0]
        self.col_start, self.col_count = cols.substart[1], cols.subshape[1]

    def rows_to_columns(self, row_slab, col_slab):
        if self._transfer is None:
            col_slab[...] = row_slab
        else:
            self._transfer.forward(row_slab, col_slab)
        return col_slab

    def columns_to_rows(self, col_slab, row_slab):
        if self._transfer is None:
            row_slab[...] = col_slab
        else:
            self._transfer.backward(col_slab, row_slab)
        return row_slab
