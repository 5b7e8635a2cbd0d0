"""Subsurface stresses (issue 13): the patch coefficients against numerical integration of the point
loads."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from contactpetsc.reference import (
    hertz_traction_stress,
    point_load_stress,
    sliding_sphere_edge_von_mises,
)
from contactpetsc.subsurface.kernels import patch_stresses


def _panels(lo, hi, centre, depth, order=24):
    """Gauss-Legendre nodes and weights on [lo, hi], panels graded geometrically towards
    ``centre``."""
    breaks = {lo, hi}
    if lo < centre < hi:
        breaks.add(centre)
    for side in (-1, 1):
        width = depth / 4
        while width < hi - lo:
            point = centre + side * width
            if lo < point < hi:
                breaks.add(point)
            width *= 2
    breaks = np.array(sorted(breaks))
    nodes, weights = np.polynomial.legendre.leggauss(order)
    a, b = breaks[:-1, None], breaks[1:, None]
    return (0.5 * (b - a) * nodes + 0.5 * (a + b)).ravel(), (0.5 * (b - a) * weights).ravel()


def integrated_point_loads(x, y, z, half_x, half_y, nu, load):
    """The stress at (x, y, z) of the load spread uniformly on the patch, by quadrature of the point
    load."""
    xi, wx = _panels(-half_x, half_x, x, z)
    eta, wy = _panels(-half_y, half_y, y, z)
    values = point_load_stress(x - xi[:, None], y - eta[None, :], z, nu, load)
    return np.einsum("cij,i,j->c", values, wx, wy)


def test_point_load_stress_is_the_textbook_boussinesq_field():
    """The quadrature's integrand is right: Boussinesq's sigma_z = -3 P z^3 / (2 pi rho^5), tau_rz
    likewise, and the traction-free surface away from the load."""
    x, y, z = 0.3, -0.7, 0.45
    rho = np.sqrt(x * x + y * y + z * z)
    s = point_load_stress(np.array(x), np.array(y), np.array(z), 0.3, (1.0, 0.0, 0.0))
    assert_allclose(s[2], -3 * z**3 / (2 * np.pi * rho**5), rtol=1e-12)
    assert_allclose(s[4], -3 * x * z**2 / (2 * np.pi * rho**5), rtol=1e-12)
    cerruti = point_load_stress(np.array(x), np.array(y), np.array(z), 0.3, (0.0, 1.0, 0.0))
    assert_allclose(cerruti[2], -3 * x * z**2 / (2 * np.pi * rho**5), rtol=1e-12)
    assert_allclose(cerruti[4], -3 * x * x * z / (2 * np.pi * rho**5), rtol=1e-12)
    surface = point_load_stress(np.array(x), np.array(y), np.array(1e-12), 0.3, (1.0, 0.5, -0.2))
    assert_allclose(surface[[2, 4, 5]], 0.0, atol=1e-9)


CASES = [
    ((0.5, 0.5), (0.13, -0.29)),
    ((0.5, 0.5), (2.3, 0.9)),
    ((2.0, 0.25), (-0.4, 0.11)),
    ((0.25, 3.0), (1.7, -2.6)),
]


@pytest.mark.parametrize("half, offset", CASES)
@pytest.mark.parametrize("depth_in_patches", [0.1, 0.7, 3.0, 20.0, 100.0])
@pytest.mark.parametrize(
    "load", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)], ids=["p", "qx", "qy"]
)
def test_patch_stresses_equal_integrated_point_loads(half, offset, depth_in_patches, load):
    """Acceptance 1 of issue 13: every component, relative 1e-8 of the largest, for square and
    elongated patches, normal and both tangential loads, field points inside and outside the patch,
    depths from 0.1 to 100 patch sizes (the patch size is the smaller side)."""
    half_x, half_y = half
    nu = 0.3
    z = depth_in_patches * 2 * min(half_x, half_y)
    x, y = (
        offset[0] * min(half_x, half_y) * (1 + depth_in_patches / 10),
        offset[1] * min(half_x, half_y),
    )
    exact = integrated_point_loads(x, y, z, half_x, half_y, nu, load)
    closed = patch_stresses(x, y, z, half_x, half_y, nu, load)
    scale = np.max(np.abs(exact))
    assert scale > 0
    assert_allclose(closed, exact, rtol=0, atol=1e-8 * scale)


def test_surface_values_under_the_patch_are_the_applied_tractions():
    """Just below the loaded surface: s_zz = -p, s_xz = -q_x, s_yz = -q_y (traction equilibrium)."""
    s = patch_stresses(0.1, -0.2, 1e-10, 0.5, 0.8, 0.25, (2.0, 0.3, -0.7))
    assert_allclose(s[[2, 4, 5]], [-2.0, -0.3, 0.7], rtol=1e-8)


def _direct_layer(grid, pressure, z, nu, shear):
    """The six components at every patch centre by direct summation of the patch coefficients."""
    x, y = grid.x, grid.y
    dx = x[:, None, None, None] - x[None, None, :, None]
    dy = y[None, :, None, None] - y[None, None, None, :]
    coefficients = patch_stresses(dx, dy, z, grid.half_x, grid.half_y, nu, (1.0,) + tuple(shear))
    return np.einsum("cijkl,kl->cij", coefficients, pressure)


@pytest.mark.parametrize("shape", [(9, 6), (6, 7), (2, 3)])
@pytest.mark.parametrize("shear", [(0.0, 0.0), (0.3, 0.0), (0.0, -0.2), (0.25, -0.4)])
@pytest.mark.parametrize("z", [0.0, 0.07, 1.3])
def test_fft_layers_equal_direct_summation(shape, shear, z):
    """The padded-FFT convolution of the quarter tables' sine and cosine transforms equals the
    direct sum over patches (rectangular patches, odd and even counts; one parity class a component
    without shear, two with a shear along x or y, three oblique; the surface layer too), relative
    1e-12."""
    from mpi4py import MPI

    from contactpetsc.grid import Grid
    from contactpetsc.subsurface.volume import StressLayers

    grid = Grid(*shape, 1.8, 0.9)
    pressure = np.random.default_rng(1).uniform(0.0, 100.0, grid.shape)
    layers = StressLayers(grid, MPI.COMM_SELF, 0.27, pressure, shear)
    computed = layers(z)
    exact = _direct_layer(grid, pressure, z, 0.27, shear)
    assert_allclose(computed, exact, rtol=0, atol=1e-12 * np.max(np.abs(exact)))


def test_principal_stresses_and_von_mises_equal_the_eigenvalues():
    from contactpetsc.subsurface import derived

    rng = np.random.default_rng(4)
    s = rng.normal(size=(6, 500)) * rng.uniform(0.1, 100.0, size=500)
    # equal roots
    s[:, :3] = [
        [1.0, 1.0, 1.0],
        [2.0, 2.0, 2.0],
        [-3.0, -3.0, -3.0],
        [0, 0, 0],
        [0, 0, 0],
        [0, 0, 0],
    ]
    xx, yy, zz, xy, xz, yz = s
    tensors = np.moveaxis(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]), -1, 0)
    eigen = np.linalg.eigvalsh(tensors)[:, ::-1]
    scale = np.max(np.abs(eigen), axis=1)
    assert_allclose(
        np.array(derived.principal(s)).T / scale[:, None], eigen / scale[:, None], atol=1e-9
    )
    assert_allclose(
        derived.tresca(s) / scale, (eigen[:, 0] - eigen[:, 2]) / scale, rtol=0, atol=1e-9
    )
    invariants = derived.Deviator(s)
    assert np.all(np.abs(invariants.mean - eigen.mean(axis=1)) <= 1e-12 * scale)
    deviatoric = eigen - eigen.mean(axis=1, keepdims=True)
    assert_allclose(
        derived.von_mises(s), np.sqrt(1.5 * np.sum(deviatoric**2, axis=1)), rtol=1e-12, atol=1e-12
    )


@pytest.fixture(scope="module")
def hertz_sphere():
    """A rigid sphere on steel (nu = 0.3), 127^2 patches (the contact radius about 44 patches)."""
    from mpi4py import MPI

    from contactpetsc.builders import RIGID, STEEL, build, hertz
    from contactpetsc.materials import Material, contact_modulus
    from contactpetsc.reference import hertz_elliptic
    from contactpetsc.solver import solve

    radius, force = 20.0, 2000.0
    modulus = contact_modulus(
        Material.rigid(), Material(STEEL["young_modulus"], STEEL["poisson_ratio"])
    )
    exact = hertz_elliptic(0.5 / radius, 0.5 / radius, force, modulus)
    a = exact.semi_axis_x
    data = hertz(
        127,
        size=2.9 * a,
        radius_x=radius,
        radius_y=radius,
        force=force,
        body1=RIGID,
        body2=STEEL,
        solver={"operator": "fft"},
    )
    data["subsurface"] = {
        "depth": 1.2 * a,
        "layers": 121,
        "fields": ["max_shear", "von_mises", "stress"],
    }
    scene = build(data)
    result = solve(scene, comm=MPI.COMM_SELF)
    return scene, result, exact


def test_hertz_sphere_maximum_shear_and_axis_profile(hertz_sphere):
    """Acceptance 2 of issue 13: the maximum shear 0.310 p0 at z = 0.481 a (nu = 0.3) within 1 % in
    value and 2 % in depth, with 127^2 patches over 2.9 a and layers 0.01 a apart; and the axis
    profiles of sigma_z, sigma_r and the maximum shear within 1 % of p0 at every layer."""
    from mpi4py import MPI

    from contactpetsc.reference import hertz_sphere_axis_stresses
    from contactpetsc.subsurface.volume import StressLayers, layer_depths

    scene, result, exact = hertz_sphere
    a, p0 = exact.semi_axis_x, exact.max_pressure
    block = result.summary.subsurface  # solve() computed it
    # the closed form's maximum, by dense sampling (and the textbook values)
    depth = np.linspace(1e-6, 2.0, 200001) * a
    tau = hertz_sphere_axis_stresses(depth, a, p0, 0.3)[2]
    peak = int(np.argmax(tau))
    assert abs(tau[peak] / p0 - 0.310) < 1e-3 and abs(depth[peak] / a - 0.481) < 2e-3
    found = block.maxima["max_shear"]
    assert abs(found.value - tau[peak]) < 0.01 * tau[peak], (found, tau[peak])
    assert abs(found.location[2] - depth[peak]) < 0.02 * depth[peak], (found, depth[peak])
    assert np.hypot(*found.location[:2]) < 0.02 * a  # on the axis
    # the axis: the patch at the centre of the odd blanket
    grid = scene.grid
    centre = grid.nx // 2
    assert abs(grid.x[centre]) < 1e-12 and abs(grid.y[centre]) < 1e-12
    layers = StressLayers(grid, MPI.COMM_SELF, 0.3, result.fields["pressure"])
    zs = layer_depths(scene.subsurface)
    computed = np.array([layers(z)[:, centre, centre] for z in zs])
    sigma_z, sigma_r, tau_axis = hertz_sphere_axis_stresses(zs, a, p0, 0.3)
    assert np.max(np.abs(computed[:, 2] - sigma_z)) < 0.01 * p0
    assert np.max(np.abs(computed[:, 0] - sigma_r)) < 0.01 * p0
    assert np.max(np.abs(computed[:, 1] - sigma_r)) < 0.01 * p0
    assert np.max(np.abs(0.5 * (computed[:, 0] - computed[:, 2]) - tau_axis)) < 0.01 * p0


def _sliding_sphere(mu, n, depth_in_a, layers, size_in_a=2.9):
    """Steel on steel (K2 = 0: the pressure is Hertz's), sliding along +x with friction mu; its
    volume's block."""
    from mpi4py import MPI

    from contactpetsc.builders import STEEL, build, hertz
    from contactpetsc.materials import Material, contact_modulus
    from contactpetsc.reference import hertz_elliptic
    from contactpetsc.solver import solve

    steel = Material(STEEL["young_modulus"], STEEL["poisson_ratio"])
    radius, force = 20.0, 2000.0
    exact = hertz_elliptic(0.5 / radius, 0.5 / radius, force, contact_modulus(steel, steel))
    a = exact.semi_axis_x
    data = hertz(
        n,
        size=size_in_a * a,
        radius_x=radius,
        radius_y=radius,
        force=force,
        body1=STEEL,
        body2=STEEL,
        solver={"operator": "fft"},
        friction={"coefficient": mu, "compare_frictionless": False},
    )
    data["subsurface"] = {"depth": depth_in_a * a, "layers": layers, "fields": ["von_mises"]}
    result = solve(build(data), comm=MPI.COMM_SELF)
    return result.summary.subsurface, a, exact.max_pressure


def _oracle_maximum(start, a, p0, mu, steps=(0.04, 0.01, 0.0025)):
    """The largest von Mises stress of the exact field on the plane y = 0 near ``start`` (x, z), by
    grid refinement."""
    from contactpetsc.subsurface.derived import von_mises

    def value(x, z):
        return von_mises(hertz_traction_stress(x, 0.0, z, a, p0, mu, 0.3, angles=96, order=16))

    best = (value(*start),) + tuple(start)
    for step in steps:
        centre = best[1:]
        for i in (-2, -1, 0, 1, 2):
            for k in (-2, -1, 0, 1, 2):
                x = float(np.clip(centre[0] + i * step * a, -0.9999 * a, 0.9999 * a))
                z = max(0.0, centre[1] + k * step * a)
                candidate = value(x, z)
                if candidate > best[0]:
                    best = (candidate, x, z)
    return best


@pytest.mark.parametrize("mu", [0.2, 0.3])
def test_sliding_sphere_von_mises_maximum_below_the_surface(mu):
    """Acceptance 3 of issue 13 (mu = 0.2, and 0.3 at the transition): the maximum von Mises stress
    of the volume against the exact field of the Hertz pressure with the shear mu p (Hamilton 1983's
    field, here by quadrature of the point loads): value within 2 %, location within 2 % of a; it
    lies below the surface."""
    block, a, p0 = _sliding_sphere(mu, 127, 1.0, 101)
    found = block.maxima["von_mises"]
    x, y, z = found.location
    assert z > 0.3 * a and abs(y) < 0.02 * a, found
    value, x_exact, z_exact = _oracle_maximum((x, z), a, p0, mu)
    assert abs(found.value / value - 1) < 0.02, (found.value, value)
    assert np.hypot(x - x_exact, z - z_exact) < 0.02 * a, ((x, z), (x_exact, z_exact))


def test_sliding_sphere_von_mises_maximum_reaches_the_surface_above_mu_0_3():
    """Acceptance 3 of issue 13 (mu = 0.4): the maximum is on the surface, at the trailing edge (x =
    -a) of the contact. There the exact field has a cusp (its maximum is the limit r -> a), which
    patch-centre sampling approaches like the square root of the patch size
    (docs/subsurface_sliding.md: -4.1 % at a / h = 88, -1.6 % at 706), so the value is checked
    against the exact field at the sample point found (2 %), and the location to 2 % of a in x."""
    block, a, p0 = _sliding_sphere(0.4, 127, 1.0, 51)
    assert block.maxima["von_mises"].location[2] == 0.0, block.maxima
    surface, a, p0 = _sliding_sphere(0.4, 255, 0.001, 2)
    found = surface.maxima["von_mises"]
    x, y, z = found.location
    assert z == 0.0 and abs(x + a) < 0.02 * a, found
    from contactpetsc.subsurface.derived import von_mises

    exact_here = von_mises(hertz_traction_stress(x, y, 0.0, a, p0, 0.4, 0.3, angles=96, order=16))
    assert abs(found.value / exact_here - 1) < 0.02, (found.value, exact_here)
    edge = von_mises(
        hertz_traction_stress(-0.9999 * a, 0.0, 0.0, a, p0, 0.4, 0.3, angles=96, order=16)
    )
    assert edge > exact_here  # the exact maximum is the edge's limit


def test_sliding_sphere_surface_maximum_within_2_percent_of_the_edge_limit_at_a_over_h_706():
    """Acceptance 3 of issue 13 (mu = 0.4) at the resolution where it holds
    (docs/subsurface_sliding.md): the surface layer of the Hertz pressure (patch-centre values) with
    the shear mu p along +x on 2047^2 patches over 2.9 a (a / h = 706). Its largest von Mises sample
    is below the exact maximum, the cusp's limit at the trailing edge (the exact field at x = -a (1
    - eps), extrapolated in sqrt(eps)), by less than 2 %, within 0.02 a of it."""
    from mpi4py import MPI

    from contactpetsc.grid import Grid
    from contactpetsc.subsurface.derived import von_mises
    from contactpetsc.subsurface.volume import StressLayers

    a, p0, mu, n = 1.0, 1000.0, 0.4, 2047
    grid = Grid(n, n, 2.9 * a, 2.9 * a)
    pressure = p0 * np.sqrt(
        np.clip(1.0 - (grid.x[:, None] ** 2 + grid.y[None, :] ** 2) / (a * a), 0.0, None)
    )
    surface = von_mises(StressLayers(grid, MPI.COMM_SELF, 0.3, pressure, (mu, 0.0))(0.0))
    i, j = np.unravel_index(int(np.argmax(surface)), surface.shape)
    limit, _ = sliding_sphere_edge_von_mises(a, p0, mu, 0.3)
    assert 0.98 * limit < surface[i, j] < limit, (surface[i, j] / p0, limit / p0)
    assert math.hypot(grid.x[i] + a, grid.y[j]) < 0.02 * a, (grid.x[i], grid.y[j])


def test_singular_edge_patches_load_the_volume_with_their_whole_load():
    """With singular edge elements the volume's pressure is each patch's mean (p' times the weight's
    mean): it carries the solved load exactly, which the centre values p' w(y_c) do not (they miss
    part of the end patches' load)."""
    from mpi4py import MPI

    from contactpetsc.builders import build, roller
    from contactpetsc.solver import solve
    from contactpetsc.subsurface import surface_pressure

    result = solve(
        build(roller(16, 32, edge_elements="singular", solver={"operator": "fft"})),
        comm=MPI.COMM_SELF,
    )
    areas = result.grid.areas(result.layout.rows)
    mean = surface_pressure(result)
    load = result.summary.normal.total_load
    assert abs(np.sum(mean * areas) - load) < 1e-12 * load
    # the centre values lose load
    assert np.sum(result.fields["pressure"] * areas) < (1 - 1e-3) * load


def _direct_traction_layer(grid, pressure, traction, z, nu):
    """The six components at every patch centre of a pressure and a shear traction of their own
    (``(2,) + grid.shape``) by direct summation of the patch coefficients."""
    x, y = grid.x, grid.y
    dx = x[:, None, None, None] - x[None, None, :, None]
    dy = y[None, :, None, None] - y[None, None, None, :]
    total = 0.0
    for load, values in zip(
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), (pressure, *traction), strict=True
    ):
        coefficients = patch_stresses(dx, dy, z, grid.half_x, grid.half_y, nu, load)
        total = total + np.einsum("cijkl,kl->cij", coefficients, values)
    return total


@pytest.mark.parametrize("shape", [(9, 6), (6, 7), (2, 3)])
@pytest.mark.parametrize("z", [0.0, 0.07, 1.3])
def test_fft_layers_of_a_traction_field_equal_direct_summation(shape, z):
    """Issue 26: a stick-slip traction is a field of its own, not mu p along one direction: the
    layers of a pressure and two independent shear fields (each its own spectrum, the products of
    a component summed before its inverse transform) equal the direct sum over patches of the
    patch coefficients (another route: no FFT, no quarter tables), relative 1e-12."""
    from mpi4py import MPI

    from contactpetsc.grid import Grid
    from contactpetsc.subsurface.volume import StressLayers

    grid = Grid(*shape, 1.8, 0.9)
    rng = np.random.default_rng(2)
    pressure = rng.uniform(0.0, 100.0, grid.shape)
    traction = rng.uniform(-40.0, 40.0, (2,) + grid.shape)
    computed = StressLayers(grid, MPI.COMM_SELF, 0.27, pressure, traction=traction)(z)
    exact = _direct_traction_layer(grid, pressure, traction, z, 0.27)
    assert_allclose(computed, exact, rtol=0, atol=1e-12 * np.max(np.abs(exact)))


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.0, -1.0), (0.6, 0.8)])
def test_a_traction_field_proportional_to_the_pressure_gives_the_sliding_layers(direction):
    """The traction-field route (three fields) and the sliding route (one field, mu p s folded into
    each component's table) agree to 1e-13 when the traction is mu p s."""
    from mpi4py import MPI

    from contactpetsc.grid import Grid
    from contactpetsc.subsurface.volume import StressLayers

    grid = Grid(31, 24, 2.5, 2.0)
    r2 = grid.x[:, None] ** 2 + (grid.y[None, :] / 0.8) ** 2
    pressure = 1000.0 * np.sqrt(np.clip(1.0 - r2, 0.0, None))
    shear = (0.4 * direction[0], 0.4 * direction[1])
    traction = np.array([shear[0] * pressure, shear[1] * pressure])
    sliding = StressLayers(grid, MPI.COMM_SELF, 0.3, pressure, shear)
    field = StressLayers(grid, MPI.COMM_SELF, 0.3, pressure, traction=traction)
    for z in (0.0, 0.3):
        expected = sliding(z)
        assert_allclose(field(z), expected, rtol=0, atol=1e-13 * np.max(np.abs(expected)))


def _cattaneo_exact(x0, y0, z, a, c, p0, mu, nu):
    """The exact stresses of Cattaneo's tractions (the Hertz pressure, the shear mu p less the shear
    mu (c/a) p0 sqrt(1 - r^2/c^2) of the stick circle) at a point inside the stick circle: the
    superposition of Hertz fields with their shear (:func:`hertz_traction_stress`, the quadrature
    of the point loads; Hamilton's 1983 field), the inner disc's shear alone as the difference of
    its field with and without shear."""
    inner = p0 * c / a
    return (
        hertz_traction_stress(x0, y0, z, a, p0, mu, nu, angles=96, order=16)
        - hertz_traction_stress(x0, y0, z, c, inner, mu, nu, angles=96, order=16)
        + hertz_traction_stress(x0, y0, z, c, inner, 0.0, nu, angles=96, order=16)
    )


# points inside the stick circle, (x, y, z) / a
CATTANEO_POINTS = ((0.0, 0.0, 0.5), (0.3, 0.2, 0.25), (-0.4, 0.0, 0.1))


def test_cattaneo_tractions_stresses_converge_to_the_exact_field():
    """Issue 26 (the stresses under a stick-slip traction): Cattaneo's exact tractions (Hertz
    pressure, c = 0.6 a) sampled at the patch centres give the exact field (the point loads'
    quadrature, another route) within 2e-4 p0 in every component at a / h = 40, and second order:
    the error at a / h = 80 is below a third of it."""
    from mpi4py import MPI

    from contactpetsc.grid import Grid
    from contactpetsc.subsurface.volume import StressLayers

    a, c, p0, mu, nu = 1.0, 0.6, 1000.0, 0.4, 0.3
    errors = []
    for n in (101, 201):
        grid = Grid(n, n, 2.5 * a, 2.5 * a)
        r2 = grid.x[:, None] ** 2 + grid.y[None, :] ** 2
        pressure = p0 * np.sqrt(np.clip(1.0 - r2 / a**2, 0.0, None))
        shear = mu * pressure - mu * (c / a) * p0 * np.sqrt(np.clip(1.0 - r2 / c**2, 0.0, None))
        layers = StressLayers(
            grid, MPI.COMM_SELF, nu, pressure, traction=(shear, np.zeros(grid.shape))
        )
        worst = 0.0
        for x, y, z in CATTANEO_POINTS:
            i, j = int(np.argmin(np.abs(grid.x - x * a))), int(np.argmin(np.abs(grid.y - y * a)))
            exact = _cattaneo_exact(grid.x[i], grid.y[j], z * a, a, c, p0, mu, nu)
            worst = max(worst, float(np.max(np.abs(layers(z * a)[:, i, j] - exact))))
        errors.append(worst / p0)
    assert errors[0] < 2e-4, errors
    assert errors[1] < errors[0] / 3, errors


@pytest.mark.parametrize("body", [1, 2])
def test_a_solved_cattaneo_shift_loads_each_body_with_its_traction(body):
    """Issue 26: configs/cattaneo.toml (a/h = 60) with a [subsurface] table: the volume of the
    solved pressure and stick-slip traction against Cattaneo's exact field (Hertz's a and p0,
    Mindlin's stick radius; the point loads' quadrature) within 1e-3 p0 in every component at
    points of the stick circle, on body 2 (loaded by q) and body 1 (by -q in its mirrored frame:
    the opposite sign of the shear would be 0.1 p0 off). The summary says the shear is a field of
    its own."""
    import tomllib

    from mpi4py import MPI

    from contactpetsc.builders import build
    from contactpetsc.solver import solve
    from contactpetsc.subsurface.volume import TENSOR6
    from tests.helpers import ROOT

    with open(f"{ROOT}/configs/cattaneo.toml", "rb") as handle:
        data = tomllib.load(handle)
    data["output"] = {"formats": ["xdmf"]}
    data["subsurface"] = {"depth": 0.1, "layers": 5, "body": body}
    result = solve(build(data), comm=MPI.COMM_SELF)
    assert result.summary.subsurface.shear_traction_per_pressure is None
    force, radius, mu, nu = 100.0, 10.0, 0.5, 0.3
    modulus = 210000.0 / (2 * (1 - nu * nu))
    a = (3 * force * radius / (4 * modulus)) ** (1 / 3)
    p0 = 3 * force / (2 * math.pi * a * a)
    c = a * (1 - 0.5) ** (1 / 3)
    sign = 1.0 if body == 2 else -1.0
    grid, volume = result.grid, result.subsurface_volume
    order = [("xx", "yy", "zz", "xy", "xz", "yz").index(name) for name in TENSOR6]
    worst = 0.0
    for k, z in enumerate(volume.depths[1:], start=1):
        stress = volume.layers[k]["stress"]
        for x, y, _ in CATTANEO_POINTS:
            i, j = int(np.argmin(np.abs(grid.x - x * a))), int(np.argmin(np.abs(grid.y - y * a)))
            exact = _cattaneo_exact(grid.x[i], grid.y[j], z, a, c, p0, sign * mu, nu)[order]
            worst = max(worst, float(np.max(np.abs(stress[i, j] - exact))) / p0)
    assert worst < 1e-3, worst
