"""Sliding contact: the Cerruti coefficient, K2, and the physics of eqs. (17)-(24)."""

import math
from itertools import pairwise

import numpy as np
import pytest
from mpi4py import MPI
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import dblquad

from contactpetsc.influence.kernels import cerruti_patch
from contactpetsc.materials import Material, dundurs_beta, elastic_constant_k1, elastic_constant_k2
from contactpetsc.reference import sliding_cylinder_plane
from contactpetsc.scene import scene_from_text
from contactpetsc.solver import solve
from tests.helpers import small_scene_dict, to_toml

SELF = MPI.COMM_SELF
PATCHES = [(1.0, 1.0), (1.0, 10.0), (5.0, 0.5)]


def integrate(integrand, offset_x, offset_y, half_x, half_y):
    xs = sorted(
        {offset_x - half_x, offset_x + half_x} | ({0.0} if abs(offset_x) < half_x else set())
    )
    ys = sorted(
        {offset_y - half_y, offset_y + half_y} | ({0.0} if abs(offset_y) < half_y else set())
    )
    return sum(
        dblquad(lambda y, x: integrand(x, y), x0, x1, y0, y1, epsabs=0.0, epsrel=1e-13)[0]
        for x0, x1 in pairwise(xs)
        for y0, y1 in pairwise(ys)
    )


def offsets(a, b):
    return [
        (0.0, 0.0),
        (0.3 * a, -0.55 * b),
        (0.5 * a, 0.0),
        (2 * a, 0.0),
        (0.0, 2 * b),
        (2 * a, -2 * b),
        (-4 * a, 2 * b),
        (30 * a, -17 * b),
        (-80 * a, 60 * b),
    ]


@pytest.mark.parametrize("half_x, half_y", PATCHES)
def test_cerruti_coefficient_matches_numerical_integration(half_x, half_y):
    for ox, oy in offsets(half_x, half_y):
        expected = integrate(lambda x, y: x / (x * x + y * y), ox, oy, half_x, half_y)
        scale = integrate(lambda x, y: 1 / math.hypot(x, y), ox, oy, half_x, half_y)
        # relative 1e-9; where F' vanishes by symmetry, 1e-9 of the Boussinesq size
        assert abs(cerruti_patch(ox, oy, half_x, half_y) - expected) <= 1e-9 * max(
            abs(expected), 1e-3 * scale
        ), f"F'({ox}, {oy}) of a {2 * half_x} x {2 * half_y} patch"
        # the y-shear coefficient is the transpose
        expected_y = integrate(lambda x, y: y / (x * x + y * y), ox, oy, half_x, half_y)
        assert abs(cerruti_patch(oy, ox, half_y, half_x) - expected_y) <= 1e-9 * max(
            abs(expected_y), 1e-3 * scale
        )


def test_cerruti_coefficient_is_antisymmetric():
    rng = np.random.default_rng(2)
    ox, oy = rng.uniform(-6, 6, 40), rng.uniform(-6, 6, 40)
    f = cerruti_patch(ox, oy, 0.8, 1.7)
    assert_allclose(cerruti_patch(-ox, oy, 0.8, 1.7), -f, rtol=1e-13, atol=1e-15)
    assert_allclose(cerruti_patch(ox, -oy, 0.8, 1.7), f, rtol=1e-13, atol=1e-15)
    assert cerruti_patch(0.0, 0.0, 0.8, 1.7) == 0.0
    # a patch ahead (+x) of the field point has a positive coefficient
    assert cerruti_patch(2.0, 0.0, 0.5, 0.5) > 0


def test_k2_from_materials():
    steel, rubber, rigid = Material(2.1e5, 0.3), Material(3.45, 0.474), Material.rigid()
    assert elastic_constant_k2(steel, steel, 0.5) == 0.0
    compliance = (1 - 2 * 0.3) / (4 * math.pi * steel.shear_modulus)
    assert_allclose(elastic_constant_k2(rigid, steel, 0.8), -0.8 * compliance, rtol=1e-15)
    assert_allclose(elastic_constant_k2(steel, rigid, 0.8), 0.8 * compliance, rtol=1e-15)
    assert_allclose(dundurs_beta(rigid, steel), (1 - 2 * 0.3) / (2 * (1 - 0.3)), rtol=1e-14)
    # K2 / K1 = -mu beta
    assert_allclose(
        elastic_constant_k2(rubber, steel, 0.3) / elastic_constant_k1(rubber, steel),
        -0.3 * dundurs_beta(rubber, steel),
        rtol=1e-14,
    )


def friction_scene(
    coefficient, direction=0.0, body1=None, body2=None, n=24, operator="fft", compare=True
):
    scene = small_scene_dict()
    scene["blanket"].update(patches_x=n, patches_y=n)
    scene["solver"] = {"operator": operator, "rtol": 1e-13}
    if body1 is not None:
        scene["materials"]["body1"] = body1
    if body2 is not None:
        scene["materials"]["body2"] = body2
    scene["friction"] = {
        "coefficient": coefficient,
        "sliding_direction": direction,
        "compare_frictionless": compare,
    }
    return scene_from_text(to_toml(scene))


RIGID = {"rigid": True}
STEEL = {"young_modulus": 2.099e5, "poisson_ratio": 0.3}


def test_identical_materials_give_exactly_the_frictionless_answer():
    sliding = solve(friction_scene(0.5), comm=SELF)
    still = solve(friction_scene(0.0), comm=SELF)
    assert_array_equal(sliding.pressure, still.pressure)
    assert sliding.summary.friction.k2 == 0.0
    assert sliding.summary.friction.frictionless_max_pressure is None  # nothing to compare
    traction = sliding.fields["traction"]
    assert_allclose(traction[..., 0].sum() * sliding.grid.patch_area, 0.5 * 88960.0, rtol=1e-8)


def test_friction_machinery_is_skipped_when_k2_is_zero():
    from contactpetsc.grid import Grid
    from contactpetsc.influence import make_operator
    from contactpetsc.solver import contact_kernel

    kernel = contact_kernel(friction_scene(0.5))
    assert kernel.is_even and kernel.k2 == 0.0
    assert make_operator("fft", Grid(8, 8, 1.0, 1.0), SELF, kernel).spectrum.dtype == np.float64
    sliding = contact_kernel(friction_scene(0.5, body1=RIGID, body2=STEEL))
    assert not sliding.is_even
    assert make_operator("fft", Grid(8, 8, 1.0, 1.0), SELF, sliding).spectrum.dtype == np.complex128


def test_reversing_the_sliding_direction_mirrors_the_pressure():
    forward = solve(friction_scene(0.5, 0.0, body1=RIGID, body2=STEEL), comm=SELF)
    backward = solve(friction_scene(0.5, 180.0, body1=RIGID, body2=STEEL), comm=SELF)
    assert_allclose(
        backward.pressure, forward.pressure[::-1, :], rtol=1e-9, atol=1e-9 * forward.pressure.max()
    )
    sideways = solve(friction_scene(0.5, 90.0, body1=RIGID, body2=STEEL, n=16), comm=SELF)
    opposite = solve(friction_scene(0.5, 270.0, body1=RIGID, body2=STEEL, n=16), comm=SELF)
    assert_allclose(
        opposite.pressure,
        sideways.pressure[:, ::-1],
        rtol=1e-9,
        atol=1e-9 * sideways.pressure.max(),
    )


@pytest.mark.parametrize("direction", [0.0, 90.0, 210.0])
def test_pressure_moves_against_the_friction_force_on_the_elastic_body(direction):
    # rigid indenter on an elastic half-space: the friction force on the
    # half-space (body 2) points along the sliding direction; the pressure
    # centre and maximum move the other way (paper, Figs. 4e and 8)
    result = solve(friction_scene(0.8, direction, body1=RIGID, body2=STEEL, n=32), comm=SELF)
    friction = result.summary.friction
    along = np.array([math.cos(math.radians(direction)), math.sin(math.radians(direction))])
    assert np.dot(friction.pressure_centre_shift, along) < 0, friction
    assert np.dot(friction.max_pressure_shift, along) <= 0, friction
    assert_allclose(friction.tangential_force, 0.8 * 88960.0 * along, rtol=1e-8, atol=1e-6)
    # elastic indenter on a rigid half-space (paper's Fig. 4e): the friction
    # force on the elastic body 1 is against the sliding direction, so the
    # pressure moves along it
    flipped = solve(friction_scene(0.8, direction, body1=STEEL, body2=RIGID, n=32), comm=SELF)
    assert np.dot(flipped.summary.friction.pressure_centre_shift, along) > 0


def test_equilibrium_and_complementarity_with_friction():
    result = solve(friction_scene(1.0, 37.0, body1=RIGID, body2=STEEL, n=40), comm=SELF)
    summary = result.summary
    assert summary.normal.load_error < 1e-8
    assert result.pressure.min() >= 0.0
    assert summary.residuals.relative_penetration < 1e-8
    assert summary.residuals.relative_complementarity < 1e-8


def cylinder_scene(coefficient, patches_x=72, patches_y=33):
    scene = small_scene_dict()
    scene["geometry"] = {"type": "quadratic", "radius_x": 50.8, "radius_y": math.inf}
    scene["materials"] = {"body1": RIGID, "body2": STEEL}
    scene["load"] = {"normal_force": 26700.0}
    scene["blanket"] = {
        "size_x": 3.6,
        "size_y": 12.7,
        "patches_x": patches_x,
        "patches_y": patches_y,
    }
    scene["solver"] = {"operator": "fft", "on_edge_contact": "warn"}
    scene["friction"] = {
        "coefficient": coefficient,
        "sliding_direction": 0.0,
        "compare_frictionless": False,
    }
    return scene_from_text(to_toml(scene))


@pytest.mark.filterwarnings("ignore:the contact region reaches the edge")
@pytest.mark.parametrize("coefficient", [0.0, 0.8])
def test_long_cylinder_centre_section_matches_the_plane_solution(coefficient):
    """A rigid cylinder across x, 12.7 mm long, sliding along +x: the centre
    section against the closed-form plane solution with exponents 1/2 -+ gamma."""
    scene = cylinder_scene(coefficient)
    result = solve(scene, comm=SELF)
    grid = result.grid
    centre = grid.ny // 2
    assert abs(grid.y[centre]) < 1e-12
    section = result.pressure[:, centre]
    line_load = section.sum() * grid.patch_size_x
    body1, body2 = scene.body1, scene.body2
    kappa = coefficient * dundurs_beta(body1, body2)
    exact = sliding_cylinder_plane(
        line_load, 50.8, 1.0 / (math.pi * elastic_constant_k1(body1, body2)), kappa
    )
    expected = exact.pressure(grid.x)
    # collocation at patch centres: compare point values; the patch holding
    # each contact end samples the steep (x - x1)^(1/2 - gamma) rise and is
    # reported separately
    inner = (grid.x > exact.x_left + grid.patch_size_x) & (
        grid.x < exact.x_right - grid.patch_size_x
    )
    error_l2 = np.linalg.norm(section - expected) / np.linalg.norm(expected)
    error_inner = np.abs(section - expected)[inner].max() / expected.max()
    error_max = np.abs(section - expected).max() / expected.max()
    peak_offset = grid.x[np.argmax(section)] - exact.peak_location
    print(
        f"mu = {coefficient}: gamma = {exact.gamma:.4f}, L2 error {error_l2:.2%}, interior max "
        f"{error_inner:.2%}, max {error_max:.2%}, peak offset {peak_offset:+.4f} mm"
    )
    assert error_l2 < 0.03, f"centre-section L2 error {error_l2:.2%} against the plane solution"
    assert error_inner < 0.03, f"centre-section interior error {error_inner:.2%} of the peak"
    assert error_max < 0.05, f"centre-section error {error_max:.2%} of the peak at a contact end"
    assert abs(peak_offset) <= 1.5 * grid.patch_size_x
    centroid = np.sum(section * grid.x) / section.sum()
    exact_centroid = np.sum(expected * grid.x) / expected.sum()
    assert abs(centroid - exact_centroid) < 0.05 * (exact.x_right - exact.x_left)
    if coefficient > 0:
        assert centroid < -0.01 * (exact.x_right - exact.x_left)  # visibly shifted to -x
