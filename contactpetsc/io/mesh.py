"""The blanket as an unstructured quadrilateral mesh, for the writers.

Each patch is one cell (fields are piecewise constant, so they are cell
data); the points are the patch corners in the plane ``z = 0``.  Point
``(i, j)`` of the ``(nx+1) x (ny+1)`` corners has index ``i (ny+1) + j``;
cell ``(i, j)`` has index ``i ny + j``, the order of the fields.  Every
function takes a range of x-rows of cells, so that each rank builds only
the mesh of its own rows (the whole blanket by default).
"""
import numpy as np


def blanket_points(grid, rows=None):
    """Corner coordinates of the cells of x-rows ``rows`` (a slice; all by default), mm.

    The corner rows ``start .. stop`` (inclusive): shape
    ``((stop - start + 1)(ny + 1), 3)``; their global indices start at
    ``start (ny + 1)``.
    """
    start, stop = _bounds(grid, rows)
    x, y = np.meshgrid(grid.x_edges[start:stop + 1], grid.y_edges, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])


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
    """One row per cell of a field ``(rows, ny)`` (scalar) or ``(rows, ny, k)`` (vector): ``(cells[, k])``."""
    data = np.ascontiguousarray(values, dtype=np.float64)
    return data.reshape(cells) if data.ndim <= 2 else data.reshape(cells, data.shape[-1])


def _bounds(grid, rows):
    if rows is None:
        return 0, grid.nx
    start, stop, _ = rows.indices(grid.nx)
    return start, stop
