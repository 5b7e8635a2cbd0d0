"""The contact boundary fit of eqs. (31)-(32)."""

import numpy as np
from mpi4py import MPI
from numpy.testing import assert_allclose

from contactpetsc.boundary import contact_boundary, fit_ellipse, line_boundary
from contactpetsc.builders import build, flat_punch
from contactpetsc.solver import solve
from tests.helpers import hertz_scene, roller_scene


def test_two_point_fit_is_exact_for_an_elliptical_profile():
    # p = p0 sqrt(1 - (x - c)^2 / a^2) sampled at patch centres: F_c with N = 2 is exact
    edges = np.linspace(-3.0, 5.0, 33)
    coords = 0.5 * (edges[1:] + edges[:-1])
    centre, half = 0.9, 2.37
    # the run must be centred on c for x_c to be the ellipse's centre: choose c on a patch centre
    centre = coords[np.argmin(np.abs(coords - centre))]
    values = np.sqrt(np.clip(1.0 - ((coords - centre) / half) ** 2, 0.0, None)) * 1234.0
    assert_allclose(
        line_boundary(coords, edges, values), [centre - half, centre + half], rtol=1e-12
    )


def test_separate_runs_give_separate_boundaries():
    edges = np.linspace(0.0, 20.0, 41)
    coords = 0.5 * (edges[1:] + edges[:-1])
    values = np.zeros_like(coords)
    for c, half in ((4.25, 2.1), (14.75, 3.3)):
        values += np.sqrt(np.clip(1.0 - ((coords - c) / half) ** 2, 0.0, None))
    assert_allclose(
        line_boundary(coords, edges, values),
        [4.25 - 2.1, 4.25 + 2.1, 14.75 - 3.3, 14.75 + 3.3],
        rtol=1e-12,
    )


def test_ellipse_fit_recovers_an_ellipse():
    angle = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    points = np.column_stack([0.3 + 2.0 * np.cos(angle), -1.0 + 5.0 * np.sin(angle)])
    ellipse = fit_ellipse(points)
    assert_allclose([ellipse["semi_axis_x"], ellipse["semi_axis_y"]], [2.0, 5.0], rtol=1e-12)
    assert_allclose(ellipse["centre"], [0.3, -1.0], atol=1e-12)
    assert ellipse["rms_residual"] < 1e-12


def test_hertz_semi_axes_within_one_percent_on_the_papers_blanket():
    result = solve(hertz_scene(n=20))
    reference = result.summary.reference
    boundary = result.summary.contact_boundary
    # acceptance: within 1 % on the paper's 20 x 20 blanket (the paper's own were 1.2 % and 2.8 %
    # off)
    assert reference.error_boundary_semi_axis_x < 0.01
    assert reference.error_boundary_semi_axis_y < 0.01
    # closer than counting patches in contact
    assert reference.error_boundary_semi_axis_x < reference.error_semi_axis_x
    assert reference.error_boundary_semi_axis_y < reference.error_semi_axis_y
    assert boundary.point_count == len(result.boundary_points) > 20
    # every boundary point lies within two patches of the exact ellipse
    points = result.boundary_points
    radial = np.hypot(points[:, 0] / reference.semi_axis_x, points[:, 1] / reference.semi_axis_y)
    assert np.all(np.abs(radial - 1.0) < 2 * result.grid.patch_size_x / reference.semi_axis_x)


def test_roller_boundary_is_fitted_across_the_axis_only():
    result = solve(roller_scene(32, 16))
    boundary = result.summary.contact_boundary
    assert boundary.ellipse is None and boundary.semi_axis_y is None
    points = result.boundary_points
    assert len(points) == 2 * result.grid.ny  # one run per y-column, two ends
    # the half-width is within one x-patch of the patch count's, and inside the blanket
    assert abs(boundary.semi_axis_x - result.summary.normal.semi_axis_x) < result.grid.patch_size_x
    assert np.all(np.abs(points[:, 0]) < 0.5 * result.grid.size_x)


def test_no_fit_for_a_flat_punch():
    """A rigid flat punch touches everywhere and all four blanket edges are its own: nothing to
    fit."""
    result = solve(
        build(flat_punch(12, 8, length=6.0, width=2.0, edge_elements="constant")),
        comm=MPI.COMM_SELF,
    )
    assert result.summary.normal.contact_patches == result.grid.size  # the whole face carries load
    assert result.summary.contact_boundary is None
    assert result.boundary_points.shape == (0, 2)
    # the same fit on a Hertz contact of the same blanket does find a boundary
    hertz = contact_boundary(
        result.grid,
        np.maximum(1.0 - result.grid.x[:, None] ** 2 / 4.0 - result.grid.y[None, :] ** 2, 0.0),
        True,
        True,
    )
    assert len(hertz["points"]) > 0
