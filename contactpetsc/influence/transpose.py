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


class StreamedTranspose:
    """Row slabs -> column slabs (and back) of an ``(nrows, ncols)`` array, a block of rows at a
    time.

    The row slab is never stored: :meth:`forward` asks ``produce(lo, hi)`` for
    this rank's local rows ``lo .. hi - 1`` (e.g. their transforms along the
    row) and sends each block on at once; :meth:`backward` hands each block
    of rows to ``consume(lo, hi, block)``.  So a transform needs the column
    slab and one block of rows, not a row slab beside it (which is half the
    padded transform's size) nor MPI's packing buffers for strided types:
    each step is one ``Alltoallv`` of contiguous pieces, received straight
    into (or sent straight from) the column slab.  Rows and columns are
    block-distributed (:func:`~contactpetsc.grid.block_distribution`).
    Collective in both transfers: every rank takes the same number of steps.
    """

    def __init__(self, comm, shape, block_rows, dtype=np.complex128):
        from ..grid import block_distribution

        self.comm = comm
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        size, rank = comm.Get_size(), comm.Get_rank()
        self.rows = [block_distribution(shape[0], size, r) for r in range(size)]
        self.cols = [block_distribution(shape[1], size, r) for r in range(size)]
        self.row_start, self.row_count = self.rows[rank]
        self.col_start, self.col_count = self.cols[rank]
        self.block = max(1, int(block_rows))
        self.steps = -(-max(count for _, count in self.rows) // self.block)

    def _step(self, step, col_slab):
        """One step's layout: this rank's rows ``(lo, hi)``, and the counts and offsets of the
        packed row block (by column owner) and of the column slab (by row owner)."""
        if col_slab.shape != (self.shape[0], self.col_count) or not col_slab.flags.c_contiguous:
            raise ValueError("the column slab must be a C-contiguous (nrows, col_count) array")
        # each rank's local rows of this step (possibly none)
        spans = [
            (min(step * self.block, count), min((step + 1) * self.block, count))
            for _, count in self.rows
        ]
        lo, hi = spans[self.comm.Get_rank()]
        block_counts = [(hi - lo) * cn for _, cn in self.cols]
        block_offsets = np.concatenate([[0], np.cumsum(block_counts)[:-1]]).astype(int).tolist()
        slab_counts = [(b - a) * self.col_count for a, b in spans]
        slab_offsets = [
            (first + a) * self.col_count
            for (first, _), (a, _) in zip(self.rows, spans, strict=True)
        ]
        return (lo, hi), (block_counts, block_offsets), (slab_counts, slab_offsets)

    def _exchange(self, send, send_counts, send_offsets, receive, receive_counts, receive_offsets):
        size = self.dtype.itemsize
        self.comm.Alltoallv(
            [
                send.reshape(-1).view(np.uint8),
                ([c * size for c in send_counts], [d * size for d in send_offsets]),
            ],
            [
                receive.reshape(-1).view(np.uint8),
                ([c * size for c in receive_counts], [d * size for d in receive_offsets]),
            ],
        )

    def forward(self, produce, col_slab):
        """``col_slab`` (``(nrows, col_count)``, C-contiguous) from the row blocks ``produce``
        returns."""
        for step in range(self.steps):
            (lo, hi), packed, slab = self._step(step, col_slab)
            block = produce(lo, hi) if hi > lo else np.empty((0, self.shape[1]), self.dtype)
            # pack the block by destination: its columns of each rank, one after the other
            send = np.concatenate(
                [
                    np.ascontiguousarray(block[:, c0 : c0 + cn], dtype=self.dtype).ravel()
                    for c0, cn in self.cols
                ]
            )
            self._exchange(send, *packed, col_slab, *slab)
        return col_slab

    def backward(self, col_slab, consume):
        """Hand this rank's rows of the array whose column slab is ``col_slab`` to ``consume``, a
        block at a time."""
        for step in range(self.steps):
            (lo, hi), packed, slab = self._step(step, col_slab)
            receive = np.empty((hi - lo) * self.shape[1], self.dtype)
            self._exchange(col_slab, *slab, receive, *packed)
            if hi > lo:
                block = np.empty((hi - lo, self.shape[1]), self.dtype)
                for (c0, cn), offset in zip(self.cols, packed[1], strict=True):
                    block[:, c0 : c0 + cn] = receive[offset : offset + (hi - lo) * cn].reshape(
                        hi - lo, cn
                    )
                consume(lo, hi, block)
