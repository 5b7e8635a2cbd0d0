"""Gap functions ``f(x, y)`` between the undeformed bodies (mm).

Plain numpy: each geometry evaluates the initial separation at given points.
Only the shape of ``f`` matters; a constant offset is absorbed by the
approach ``delta``.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class QuadraticGap:
    """``f = (x - x0)^2 / (2 Rx) + (y - y0)^2 / (2 Ry)`` (paper, Results).

    ``Rx``, ``Ry`` are the relative radii of curvature of the two bodies,
    ``1/R = 1/R_1 + 1/R_2``, in mm; ``math.inf`` means flat in that direction.
    """

    radius_x: float
    radius_y: float
    origin_x: float = 0.0
    origin_y: float = 0.0

    @property
    def curvature_x(self):
        """``1 / (2 Rx)``, 1/mm."""
        return 0.0 if math.isinf(self.radius_x) else 0.5 / self.radius_x

    @property
    def curvature_y(self):
        """``1 / (2 Ry)``, 1/mm."""
        return 0.0 if math.isinf(self.radius_y) else 0.5 / self.radius_y

    def gap(self, x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return self.curvature_x * (x - self.origin_x) ** 2 + self.curvature_y * (y - self.origin_y) ** 2


@dataclass(frozen=True)
class HeightMapGap:
    """A gap given as values at the patch centres of the blanket.

    ``values`` has shape ``(nx, ny)`` (axis 0 along x); it is read from a
    file by the scene and its shape is checked against the blanket there.
    """

    values: np.ndarray

    def gap_on_rows(self, rows):
        """The gap on a slab of x-rows (a ``slice``)."""
        return np.asarray(self.values[rows], dtype=float)


def gap_on_layout(geometry, layout):
    """The initial gap on the rows of ``layout``, shape ``layout.local_shape``.

    Not collective.
    """
    if isinstance(geometry, HeightMapGap):
        return geometry.gap_on_rows(layout.rows)
    x = layout.local_x()[:, None]
    y = layout.grid.y[None, :]
    return geometry.gap(x, y)
