"""The blanket as an unstructured quadrilateral mesh, for the writers.

Each patch is one cell (fields are piecewise constant, so they are cell
data); the points are the patch corners in the plane ``z = 0``.  Point
``(i, j)`` of the ``(nx+1) x (ny+1)`` corners has index ``i (ny+1) + j``;
cell ``(i, j)`` has index ``i ny + j``, the order of the fields.
"""
import numpy as np


def blanket_points(grid):
    """Corner coordinates, shape ``((nx+1)(ny+1), 3)``, mm."""
    x, y = np.meshgrid(grid.x_edges, grid.y_edges, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])


def blanket_quads(grid):
    """Quadrilateral connectivity (counter-clockwise), shape ``(nx ny, 4)``."""
    stride = grid.ny + 1
    i, j = np.meshgrid(np.arange(grid.nx), np.arange(grid.ny), indexing="ij")
    corner = (i * stride + j).ravel()
    return np.column_stack([corner, corner + stride, corner + stride + 1, corner + 1]).astype(np.int64)


def cell_array(grid, values):
    """One row per cell: shape ``(nx ny,)`` for scalars, ``(nx ny, k)`` for vectors."""
    data = np.ascontiguousarray(values, dtype=np.float64)
    return data.reshape(grid.size) if data.ndim == 2 else data.reshape(grid.size, -1)
