"""Singular edge elements (eqs. (25)-(30)) and graded patches.

The coefficients are checked against adaptive quadrature written here from
the paper's own formula (eq. (26)'s logarithm, QUADPACK's algebraic weight
for the edge singularity); the solver against the closed-form plane-strain
flat punch and against the independent graded-patch discretisation.
"""

import math
from itertools import pairwise

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate

from contactpetsc.grid import Grid
from contactpetsc.influence.singular import EdgeWeight, singular_table
from contactpetsc.scene import scene_from_text
from contactpetsc.solver import solve
from tests.helpers import roller_scene


def paper_log(ox, oy, half_x):
    """The log of eq. (26), ``int_{ox-A}^{ox+A} d xi / sqrt(xi^2 + oy^2)``, cancellation-free."""

    def part(c):  # log(c + sqrt(c^2 + oy^2))
        r = math.hypot(c, oy)
        return math.log(c + r) if c >= 0 else math.log(oy * oy / (r - c))

    return part(ox + half_x) - part(ox - half_x)


def reference_coefficient(grid, m, i, j):
    """``F''`` of eq. (26) by adaptive quadrature in ``eta`` (no change of variable)."""
    half = 0.5 * grid.size_y
    half_x, ox, yi = grid.half_x, m * grid.patch_size_x, grid.y[i]
    lower, upper = grid.y_edges[j], grid.y_edges[j + 1]
    cuts = [lower] + ([yi] if lower < yi < upper else []) + [upper]
    # the edge pieces: the singular weight on one half, plain quadrature on the other
    if cuts[0] == -half:
        cuts.insert(1, 0.5 * (cuts[0] + cuts[1]))
    if cuts[-1] == half:
        cuts.insert(-1, 0.5 * (cuts[-1] + cuts[-2]))

    def log_term(eta):
        return half * paper_log(ox, eta - yi, half_x) if eta != yi else 0.0

    total = 0.0
    for a, b in pairwise(cuts):
        options = dict(epsabs=0.0, epsrel=1e-13, limit=200)
        if a == -half:  # (eta + l)^(-1/2) as QUADPACK's algebraic weight
            value = integrate.quad(
                lambda e: log_term(e) / math.sqrt(half - e),
                a,
                b,
                weight="alg",
                wvar=(-0.5, 0.0),
                **options,
            )[0]
        elif b == half:
            value = integrate.quad(
                lambda e: log_term(e) / math.sqrt(e + half),
                a,
                b,
                weight="alg",
                wvar=(0.0, -0.5),
                **options,
            )[0]
        else:
            value = integrate.quad(
                lambda e: log_term(e) / math.sqrt((half - e) * (half + e)), a, b, **options
            )[0]
        total += value
    return total


@pytest.mark.parametrize(
    "nx, ny, size_x, size_y", [(8, 10, 1.6, 12.7), (3, 7, 0.9, 2.0), (4, 12, 12.0, 1.0)]
)
def test_singular_coefficients_match_adaptive_quadrature(nx, ny, size_x, size_y):
    grid = Grid(nx, ny, size_x, size_y)
    table = singular_table(grid, EdgeWeight(0.5 * size_y, grid.y_edges), range(nx))
    worst = 0.0
    for m in sorted({0, 1, 2, nx - 1}):
        for i in range(ny):
            for j in range(ny):
                expected = reference_coefficient(grid, m, i, j)
                worst = max(worst, abs(table[m, i, j] - expected) / abs(expected))
    # every pair, the edge patches (j = 0, ny - 1) and the field point's own patch included
    assert worst < 1e-8, f"largest relative error of F'' {worst:.2e}"


def test_equilibrium_row_is_the_integral_of_the_weight():
    grid = Grid(4, 9, 1.0, 3.0)
    weight = EdgeWeight(1.5, grid.y_edges)
    for j, value in enumerate(weight.integrals()):
        a, b = grid.y_edges[j], grid.y_edges[j + 1]
        expected = integrate.quad(
            lambda e: 1.5 / math.sqrt((1.5 - e) * (1.5 + e)), a, b, epsabs=0, epsrel=1e-12
        )[0]
        assert_allclose(value, expected, rtol=1e-10)
    # eq. (29) summed over a column is 2A pi l: the weight integrates to pi l
    assert_allclose(weight.integrals().sum(), math.pi * 1.5, rtol=1e-14)


def punch_scene(
    nx, ny, length_x=40.0, half_width=1.0, edge_elements="singular", spacing_y="uniform"
):
    return scene_from_text(f"""
title = "flat strip punch {nx} x {ny}"
[geometry]
type = "flat_punch"
[materials.body1]
rigid = true
[materials.body2]
young_modulus = 2.099e5
poisson_ratio = 0.3
[load]
normal_force = 1000.0
[blanket]
size_x = {length_x}
size_y = {2 * half_width}
patches_x = {nx}
patches_y = {ny}
edge_elements = "{edge_elements}"
spacing_y = "{spacing_y}"
""")


def graded_line_load(nx, ny):
    """The middle section's line load ``P' = int p dy`` (N/mm) of the punch on constant elements
    over a cosine-graded blanket: the dense graded operator, not the singular elements' (issue 25,
    item 6c)."""
    result = solve(punch_scene(nx, ny, edge_elements="constant", spacing_y="cosine"))
    grid = result.grid
    return float(np.sum(result.allgather("pressure")[grid.nx // 2] * grid.sides_y))


def test_flat_strip_punch_matches_the_plane_strain_solution():
    """The plane-strain punch's ``p = P' / (pi sqrt(l^2 - y^2))`` and ``K = P' / sqrt(pi l)`` at the
    middle section, with ``P'`` from an independent route: constant elements on a cosine-graded
    blanket (32 y-patches, within 1e-5 of 64's, 22.1237 N/mm; the singular solves give 22.1238 at
    32)."""
    reference = graded_line_load(80, 32)
    middle_values, edge_pressures = [], []
    for ny in (8, 16, 32):
        result = solve(punch_scene(80, ny))
        grid = result.grid
        coefficient = result.allgather("pressure_coefficient")
        pressure = result.allgather("pressure")
        # p' constant along y away from the punch's x-ends (two widths in)
        away = np.abs(grid.x) < 0.5 * grid.size_x - 4.0
        section = coefficient[away]
        spread = (section.max(axis=1) - section.min(axis=1)) / section.mean(axis=1)
        assert spread.max() < 0.01, f"p' varies by {spread.max():.2%} along y at ny = {ny}"
        # the middle section: p = P' / (pi sqrt(l^2 - y^2)), int p dy = pi l p' with l = 1
        middle = grid.nx // 2
        assert_allclose(math.pi * coefficient[middle].mean(), reference, rtol=1e-3)
        exact = reference / (math.pi * np.sqrt(1.0 - grid.y**2))
        assert_allclose(pressure[middle], exact, rtol=1e-3)
        # and the stress intensity factor K = P' / sqrt(pi l) of the plane-strain punch
        intensity = result.summary.stress_intensity
        assert_allclose(intensity.upper[middle], reference / math.sqrt(math.pi), rtol=1e-3)
        assert_allclose(intensity.lower[middle], intensity.upper[middle], rtol=1e-9)
        middle_values.append(coefficient[middle].mean())
        edge_pressures.append(pressure[middle, -1])
    # p' converges (differences shrink) while p at the edge patch grows like sqrt(ny)
    changes = np.abs(np.diff(middle_values))
    assert changes[1] < 0.5 * changes[0], f"p' at the middle: {middle_values}"
    assert_allclose(np.array(edge_pressures[1:]) / edge_pressures[:-1], math.sqrt(2.0), rtol=0.05)


def line_loads(result):
    """Load per unit length along y (N/mm) at the y-patch centres."""
    grid = result.grid
    loads = result.allgather("pressure_coefficient" if result.scene.singular_edges else "pressure")
    factors = (
        result.grid.patch_size_x * EdgeWeight(0.5 * grid.size_y, grid.y_edges).integrals()
        if result.scene.singular_edges
        else grid.sides_x[:, None] * grid.sides_y[None, :]
    )
    column = (loads * factors).sum(axis=0)
    return grid.y, column / grid.sides_y


def test_singular_and_graded_rollers_agree_away_from_the_edges():
    singular = solve(roller_scene(32, 32, edge_elements="singular"))
    graded = solve(roller_scene(32, 32, spacing_y="cosine"))
    y, q = line_loads(singular)
    y_graded, q_graded = line_loads(graded)
    inner = np.abs(y) < 0.8 * 6.35
    difference = np.abs(np.interp(y[inner], y_graded, q_graded) / q[inner] - 1.0)
    assert difference.max() < 0.02, (
        f"line loads differ by {difference.max():.2%} away from the edges"
    )
    for result in (singular, graded):
        assert result.summary.normal.load_error < 1e-10
        assert result.summary.residuals.min_pressure >= 0.0
    assert_allclose(singular.approach, graded.approach, rtol=0.01)


def test_roller_stress_intensity_converges():
    # refined along the roller, where the edge layer is (contact width ~ 1.6 mm)
    values = []
    for ny in (64, 128, 256):
        result = solve(roller_scene(32, ny, edge_elements="singular", operator="fft"))
        intensity = result.summary.stress_intensity
        middle = result.grid.nx // 2
        values.append(intensity.upper[middle])
        # the aligned roller is symmetric
        assert_allclose(intensity.lower, intensity.upper, rtol=1e-8)
    changes = np.abs(np.diff(values))
    assert changes[1] < 0.8 * changes[0], f"K at the middle of the edge: {values}"
    assert changes[1] < 0.02 * values[-1]


def test_extrapolated_stress_intensity_converges_faster():
    """analysis.edge_extrapolation: K* = 2 K(h) - K(2h) at the middle of the end changes by <= 0.25
    % from ny = 256 to 512 (the raw K by about 0.6 %), with a reported error estimate that covers
    the change."""
    from contactpetsc.builders import build, roller

    blocks = {}
    for ny in (256, 512):
        scene = build(
            roller(
                64,
                ny,
                size_x=3.2,
                edge_elements="singular",
                solver={"operator": "fft"},
                analysis={"edge_extrapolation": True},
            )
        )
        blocks[ny] = solve(scene).summary.stress_intensity.extrapolated.middle_lower
    coarse, fine = blocks[256], blocks[512]
    change = abs(fine.value - coarse.value) / fine.value
    raw_change = abs(fine.grids[0] - coarse.grids[0]) / fine.grids[0]
    assert change <= 2.5e-3 < raw_change, (change, raw_change)
    assert fine.asymptotic and 0.5 <= fine.observed_order_of_k <= 1.5, fine
    # the estimate of K*'s error at ny = 256 is of the size of the change to ny = 512
    assert 0.2 < coarse.error_estimate / abs(fine.value - coarse.value) < 5.0, (coarse, fine)
