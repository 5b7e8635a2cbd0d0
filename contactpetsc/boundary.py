"""The boundary of the contact region from the pressures (eqs. (31)-(32)).

Along each line of patches the pressure is covered by the paper's function

    F_c(x) = sqrt(sum_i l_i(x) P_i^2),  l_i Lagrange weights in x^2,

which has an infinite slope where it meets the contact plane.  With the two
outermost points of a run of contact (the paper's ``N = 2``, exact for an
ellipse) ``F_c^2`` is linear in ``(x - x_c)^2`` and its zero ``x_0`` is the
boundary point of that run's end; ``x_c`` is the middle of the run.  The
root is kept between the outermost patch in contact and the first one out of
contact.  Runs of fewer than three patches (tips) are left to the lines
that cross them.  Lines run along x at each y-column and along y at each x-row,
except along an axis whose blanket edges are the body's own sharp ends (a
roller's), where the pressure does not fall to zero.

The semi-axes are reported two ways: the half-extents of the boundary points,
and those of the axis-aligned ellipse fitted to all of them by least squares
(with its residual, which says whether the region is an ellipse at all).
On the paper's 20 x 20 Hertz blanket the ellipse fit is within 0.3 % of
the exact semi-axes; the half-extents are within 2.3 %.
"""

import math

import numpy as np


def _runs(mask):
    """``(start, stop)`` of each maximal run of True in a 1-D mask."""
    padded = np.concatenate([[False], mask, [False]])
    changes = np.flatnonzero(padded[1:] != padded[:-1])
    return list(zip(changes[::2], changes[1::2], strict=True))


def _end_root(coords, values, outer, inner, beyond, centre):
    """Zero of ``F_c^2`` through ``(coords[outer], coords[inner])``, measured from ``centre``."""
    s_outer = (coords[outer] - centre) ** 2
    s_inner = (coords[inner] - centre) ** 2
    slope = (values[outer] ** 2 - values[inner] ** 2) / (s_outer - s_inner)
    direction = 1.0 if coords[outer] > centre else -1.0
    if not slope < 0.0:
        # pressure not falling towards the boundary: the patch edge is the best estimate
        return coords[outer] + 0.5 * (beyond - coords[outer])
    root = centre + direction * math.sqrt(max(s_outer - values[outer] ** 2 / slope, 0.0))
    low, high = sorted((coords[outer], beyond))
    return min(max(root, low), high)


def line_boundary(coords, edges, values):
    """Boundary points along one line of patches: a list of coordinates.

    ``coords`` are the patch centres, ``edges`` the patch boundaries and
    ``values`` the pressures (> 0 in contact).
    """
    points = []
    for start, stop in _runs(values > 0.0):
        if stop - start < 3:
            continue  # a tip of one or two patches: its ends come from the crossing lines
        centre = 0.5 * (coords[start] + coords[stop - 1])
        beyond_low = coords[start - 1] if start > 0 else edges[0]
        beyond_high = coords[stop] if stop < len(coords) else edges[-1]
        points.append(_end_root(coords, values, start, start + 1, beyond_low, centre))
        points.append(_end_root(coords, values, stop - 1, stop - 2, beyond_high, centre))
    return points


def fit_ellipse(points):
    """Axis-aligned ellipse through ``points`` (least squares); None if not an ellipse.

    Fits ``a x^2 + b y^2 + c x + d y = 1``; returns a dict with the centre,
    semi-axes and the RMS of the relative radial residual.
    """
    points = np.asarray(points, dtype=float)
    if len(points) < 5:
        return None
    shift = points.mean(axis=0)
    x, y = (points - shift).T
    design = np.column_stack([x * x, y * y, x, y])
    coeffs = np.linalg.lstsq(design, np.ones(len(x)), rcond=None)[0]
    a, b, c, d = coeffs
    if not (a > 0 and b > 0):
        return None
    centre_x, centre_y = -c / (2 * a), -d / (2 * b)
    scale = 1.0 + a * centre_x**2 + b * centre_y**2
    semi_x, semi_y = math.sqrt(scale / a), math.sqrt(scale / b)
    radial = np.sqrt(((x - centre_x) / semi_x) ** 2 + ((y - centre_y) / semi_y) ** 2)
    return {
        "centre": [centre_x + shift[0], centre_y + shift[1]],
        "semi_axis_x": semi_x,
        "semi_axis_y": semi_y,
        "rms_residual": float(np.sqrt(np.mean((radial - 1.0) ** 2))),
    }


def points_along_x(grid, columns, column_start=0):
    """Boundary points of the lines along x through the columns ``column_start ..``: array
    ``(k, 2)``.

    ``columns`` is the pressure on every x of those y-columns, shape
    ``(nx, count)`` (a column slab: each rank fits its own lines).
    """
    points = [
        (x0, grid.y[column_start + j])
        for j in range(columns.shape[1])
        for x0 in line_boundary(grid.x, grid.x_edges, columns[:, j])
    ]
    return np.array(points, dtype=float).reshape(-1, 2)


def points_along_y(grid, rows, row_start=0):
    """Boundary points of the lines along y through the x-rows ``row_start ..``: array
    ``(k, 2)``."""
    points = [
        (grid.x[row_start + i], y0)
        for i in range(rows.shape[0])
        for y0 in line_boundary(grid.y, grid.y_edges, rows[i])
    ]
    return np.array(points, dtype=float).reshape(-1, 2)


def boundary_from_points(from_x, from_y, along_x=True, along_y=True):
    """The semi-axes and ellipse of the boundary points of both line families (see
    :func:`contact_boundary`)."""

    def half_extent(values):
        return 0.5 * float(values.max() - values.min()) if values.size else None

    points = np.concatenate([from_x, from_y])
    return {
        "points": points,
        "semi_axis_x": half_extent(from_x[:, 0]),
        "semi_axis_y": half_extent(from_y[:, 1]),
        "ellipse": fit_ellipse(points) if (along_x and along_y) else None,
    }


def contact_boundary(grid, pressure, along_x=True, along_y=True):
    """Boundary points and semi-axes of the contact region (global pressure, one process).

    The distributed fit (:func:`contactpetsc.results.boundary_summary`) runs
    the same line fits on each rank's column and row slabs.

    Parameters
    ----------
    grid : Grid
    pressure : numpy.ndarray
        Shape ``(nx, ny)``.
    along_x, along_y : bool
        Whether to fit lines running along that axis (False where the
        blanket's edges on that axis are the body's sharp ends).

    Returns
    -------
    dict
        ``points`` (array ``(k, 2)``, mm), ``semi_axis_x``, ``semi_axis_y``
        (half-extents of the points; None without points on that axis), and
        ``ellipse`` (see :func:`fit_ellipse`, None when not fitted).
    """
    empty = np.empty((0, 2))
    from_x = points_along_x(grid, pressure) if along_x else empty
    from_y = points_along_y(grid, pressure) if along_y else empty
    return boundary_from_points(from_x, from_y, along_x, along_y)
