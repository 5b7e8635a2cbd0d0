"""The blanket as an unstructured quadrilateral mesh, for the writers.

Each patch is one cell (fields are piecewise constant, so they are cell
data); the points are the patch corners in the plane ``z = 0``.  Point
``(i, j)`` of the ``(nx+1) x (ny+1)`` corners has index ``i (ny+1) + j``;
cell ``(i, j)`` has index ``i ny + j``, the order of the fields.  Every
function takes a range of x-rows, so that each rank builds only the mesh
of its own rows, and the writers a bounded block of them at a time
(:func:`row_blocks`): writing adds a few MiB to a rank's memory, not a
copy of its fields.
"""
import numpy as np

# the largest block of mesh or field data a writer makes at a time
BLOCK_BYTES = 4 << 20


def row_blocks(start, stop, row_bytes):
    """Consecutive ``(first, last)`` ranges that cover rows ``start .. stop - 1``, each at most ``BLOCK_BYTES``."""
    step = max(1, BLOCK_BYTES // max(1, row_bytes))
    return [(first, min(first + step, stop)) for first in range(start, stop, step)]


def corner_points(grid, start, stop):
    """Coordinates of the corner rows ``start .. stop - 1`` (mm), shape ``((stop - start)(ny + 1), 3)``.

    Their global indices start at ``start (ny + 1)``.
    """
    x, y = np.meshgrid(grid.x_edges[start:stop], grid.y_edges, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])


def blanket_points(grid, rows=None):
    """Corner coordinates of the cells of x-rows ``rows`` (a slice; all by default): corner rows ``start .. stop``."""
    start, stop = _bounds(grid, rows)
    return corner_points(grid, start, stop + 1)


def blanket_quads(grid, rows=None, first_point=0):
    """Quadrilateral connectivity (counter-clockwise) of the cells of x-rows ``rows``, shape ``(cells, 4)``.

    Point indices are global less ``first_point`` (the index of the first
    point of a piece that holds only its own corner rows).
    """
    start, stop = _bounds(grid, rows)
    stride = grid.ny + 1
    i, j = np.meshgrid(np.arange(start, stop), np.arange(grid.ny), indexing="ij")
    corner = (i * stride + j).ravel() - first_point
    return np.column_stack([corner, corner + stride, corner + stride + 1, corner + 1]).astype(np.int64)


def cell_array(values, cells):
    """One row per cell of a field ``(rows, ny)`` (scalar) or ``(rows, ny, k)`` (vector): ``(cells[, k])``.

    A view of ``values`` when it is contiguous float64 (the solver's fields are).
    """
    data = np.ascontiguousarray(values, dtype=np.float64)
    return data.reshape(cells) if data.ndim <= 2 else data.reshape(cells, data.shape[-1])


def point_blocks(grid, start, stop):
    """The points of corner rows ``start .. stop - 1`` a block at a time: ``(global index of the first, points)``."""
    for first, last in row_blocks(start, stop, (grid.ny + 1) * 3 * 8):
        yield first * (grid.ny + 1), corner_points(grid, first, last)


def quad_blocks(grid, start, stop, first_point=0):
    """The quadrilaterals of cell rows ``start .. stop - 1`` a block at a time: ``(global index of the first, quads)``."""
    for first, last in row_blocks(start, stop, grid.ny * 4 * 8):
        yield first * grid.ny, blanket_quads(grid, slice(first, last), first_point)


def field_blocks(values, start, ny):
    """The cells of a field's local rows (global rows ``start ..``) a block at a time: ``(global index of the first, cells)``."""
    rows = len(values)
    for first, last in row_blocks(0, rows, values[0].nbytes if rows else 1):
        yield (start + first) * ny, cell_array(values[first:last], (last - first) * ny)


def _bounds(grid, rows):
    if rows is None:
        return 0, grid.nx
    start, stop, _ = rows.indices(grid.nx)
    return start, stop
