"""The blanket as an unstructured quadrilateral mesh, for the writers.

Each patch is one cell (fields are piecewise constant, so they are cell
data; :class:`CornerField` makes their point-data copies, the mean of the
cells around each corner); the points are the patch corners in the plane
``z = 0``.  Point
``(i, j)`` of the ``(nx+1) x (ny+1)`` corners has index ``i (ny+1) + j``;
cell ``(i, j)`` has index ``i ny + j``, the order of the fields.  Every
function takes a range of x-rows, so that each rank builds only the mesh
of its own rows, and the writers a bounded block of them at a time
(:func:`row_blocks`): writing adds a few MiB to a rank's memory, not a
copy of its fields.
"""

import numpy as np
from mpi4py import MPI

# the largest block of mesh or field data a writer makes at a time
BLOCK_BYTES = 4 << 20


def row_blocks(start, stop, row_bytes):
    """Consecutive ``(first, last)`` ranges that cover rows ``start .. stop - 1``, each at most
    ``BLOCK_BYTES``."""
    step = max(1, BLOCK_BYTES // max(1, row_bytes))
    return [(first, min(first + step, stop)) for first in range(start, stop, step)]


def corner_points(grid, start, stop):
    """Coordinates of the corner rows ``start .. stop - 1`` (mm), shape
    ``((stop - start)(ny + 1), 3)``.

    Their global indices start at ``start (ny + 1)``.
    """
    x, y = np.meshgrid(grid.x_edges[start:stop], grid.y_edges, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])


def blanket_points(grid, rows=None):
    """Corner coordinates of the cells of x-rows ``rows`` (a slice; all by default): corner rows
    ``start .. stop``."""
    start, stop = _bounds(grid, rows)
    return corner_points(grid, start, stop + 1)


def blanket_quads(grid, rows=None, first_point=0):
    """Quadrilateral connectivity (counter-clockwise) of the cells of x-rows ``rows``, shape
    ``(cells, 4)``.

    Point indices are global less ``first_point`` (the index of the first
    point of a piece that holds only its own corner rows).
    """
    start, stop = _bounds(grid, rows)
    stride = grid.ny + 1
    i, j = np.meshgrid(np.arange(start, stop), np.arange(grid.ny), indexing="ij")
    corner = (i * stride + j).ravel() - first_point
    return np.column_stack([corner, corner + stride, corner + stride + 1, corner + 1]).astype(
        np.int64
    )


def cell_array(values, cells):
    """One row per cell of a field ``(rows, ny)`` (scalar) or ``(rows, ny, k)`` (vector):
    ``(cells[, k])``.

    A view of ``values`` when it is contiguous float64 (the solver's fields are).
    """
    data = np.ascontiguousarray(values, dtype=np.float64)
    return data.reshape(cells) if data.ndim <= 2 else data.reshape(cells, data.shape[-1])


def point_blocks(grid, start, stop):
    """The points of corner rows ``start .. stop - 1`` a block at a time:
    ``(global index of the first, points)``."""
    for first, last in row_blocks(start, stop, (grid.ny + 1) * 3 * 8):
        yield first * (grid.ny + 1), corner_points(grid, first, last)


def quad_blocks(grid, start, stop, first_point=0):
    """The quadrilaterals of cell rows ``start .. stop - 1`` a block at a time:
    ``(global index of the first, quads)``."""
    for first, last in row_blocks(start, stop, grid.ny * 4 * 8):
        yield first * grid.ny, blanket_quads(grid, slice(first, last), first_point)


def field_blocks(values, start, ny):
    """The cells of a field's local rows (global rows ``start ..``) a block at a time:
    ``(global index of the first, cells)``."""
    rows = len(values)
    for first, last in row_blocks(0, rows, values[0].nbytes if rows else 1):
        yield (start + first) * ny, cell_array(values[first:last], (last - first) * ny)


def _bounds(grid, rows):
    if rows is None:
        return 0, grid.nx
    start, stop, _ = rows.indices(grid.nx)
    return start, stop


class CornerField:
    """A field's values at the patch corners: the mean of the (one, two or four) cells around each
    corner.

    Point data, for contours and warping without ParaView's "Cell Data to
    Point Data" filter (the same mean).  Collective at construction: each
    rank learns the cell rows just below and above its own (a row each from
    its neighbours); :meth:`blocks` then makes the corner rows ``start ..
    stop - 1`` a bounded block at a time, without communication, so that a
    writer may call it in its own order (ranks taking turns).  A rank holds
    two rows of its neighbours, no more.
    """

    def __init__(self, values, layout, comm):
        self.values, self.ny = values, layout.grid.ny
        self.start, self.count = layout.row_start, layout.row_count
        self.halo = {}
        if not self.count:
            comm.allgather(0)
            return
        # the neighbours are the nearest ranks that hold rows (a rank may hold none when nx < ranks)
        counts, rank = comm.allgather(self.count), comm.Get_rank()
        below = next((r for r in range(rank - 1, -1, -1) if counts[r]), None)
        above = next((r for r in range(rank + 1, len(counts)) if counts[r]), None)
        edge_shape = np.shape(values)[1:]
        requests = []
        for neighbour, mine, tag_out, tag_in in (
            (below, values[0], 1, 2),
            (above, values[-1], 2, 1),
        ):
            if neighbour is None:
                continue
            received = np.empty(edge_shape)
            requests.append(
                comm.Isend(
                    np.ascontiguousarray(mine, dtype=np.float64), dest=neighbour, tag=tag_out
                )
            )
            requests.append(comm.Irecv(received, source=neighbour, tag=tag_in))
            self.halo[self.start - 1 if neighbour == below else self.start + self.count] = received
        MPI.Request.Waitall(requests)

    def _cell_row(self, i):
        if self.start <= i < self.start + self.count:
            return self.values[i - self.start]
        return self.halo.get(i)

    def _pair_sums(self, row):
        """Sums of the cells left and right of each corner of one cell row, and how many there
        are."""
        sums = np.zeros((self.ny + 1,) + np.shape(row)[1:])
        sums[:-1] += row
        sums[1:] += row
        counts = np.full(self.ny + 1, 2.0)
        counts[0] = counts[-1] = 1.0
        return sums, counts

    def blocks(self, start, stop):
        """Corner rows ``start .. stop - 1`` a block at a time:
        ``(global index of the first point, values)``."""
        shape = np.shape(self.values)[2:]
        row_bytes = (self.ny + 1) * 8 * int(np.prod(shape, dtype=int))
        for first, last in row_blocks(start, stop, row_bytes):
            pairs = [self._cell_row(i) for i in range(first - 1, last)]
            pairs = [None if row is None else self._pair_sums(row) for row in pairs]
            out = np.zeros((last - first, self.ny + 1) + shape)
            counts = np.zeros((last - first, self.ny + 1))
            for k in range(last - first):
                # the cell rows below and above corner row first + k
                for pair in (
                    pairs[k],
                    pairs[k + 1],
                ):
                    if pair is not None:
                        out[k] += pair[0]
                        counts[k] += pair[1]
            out /= counts.reshape(counts.shape + (1,) * len(shape))
            yield first * (self.ny + 1), out.reshape(((last - first) * (self.ny + 1),) + shape)
