"""The exact Hertz solution, checked by independent numerical integration."""

import math

import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

from contactpetsc.reference import hertz_elliptic

E_STAR = 115329.67  # MPa, K1 = 2.76e-6 /MPa
PAPER_CURVATURES = (1 / (2 * 50.8), 1 / (2 * 101.6))


def displacement_of_hertz_pressure(solution, x0, y0, k1):
    """K1 * int p / R over the ellipse, in polar coordinates about (x0, y0)."""
    a, b = solution.semi_axis_x, solution.semi_axis_y

    def radial_extent(theta):
        c, s = math.cos(theta), math.sin(theta)
        qa, qb = (c / a) ** 2 + (s / b) ** 2, x0 * c / a**2 + y0 * s / b**2
        qc = (x0 / a) ** 2 + (y0 / b) ** 2 - 1.0
        return (-qb + math.sqrt(qb * qb - qa * qc)) / qa

    def ray(theta):
        extent = radial_extent(theta)
        value, _ = quad(
            lambda r: solution.pressure(x0 + r * math.cos(theta), y0 + r * math.sin(theta)),
            0.0,
            extent,
            epsabs=0.0,
            epsrel=1e-12,
            limit=200,
        )
        return value

    total, _ = quad(ray, 0.0, 2 * math.pi, epsabs=0.0, epsrel=1e-11, limit=200)
    return k1 * total


@pytest.mark.parametrize("curvatures", [PAPER_CURVATURES, (0.01, 0.01), (0.002, 0.05)])
def test_hertz_solution_satisfies_the_contact_equations(curvatures):
    solution = hertz_elliptic(*curvatures, 88960.0, E_STAR)
    k1 = 1.0 / (math.pi * E_STAR)
    # equilibrium: int p = 2/3 pi a b p0 = P
    assert_allclose(
        2 / 3 * math.pi * solution.semi_axis_x * solution.semi_axis_y * solution.max_pressure,
        88960.0,
        rtol=1e-13,
    )
    # displacement = delta - f inside the contact (eq. 11), at the centre and off it
    for fx, fy in [(0.0, 0.0), (0.5, 0.3), (-0.2, 0.8)]:
        x0, y0 = fx * solution.semi_axis_x, fy * solution.semi_axis_y
        gap = curvatures[0] * x0**2 + curvatures[1] * y0**2
        assert_allclose(
            displacement_of_hertz_pressure(solution, x0, y0, k1),
            solution.approach - gap,
            rtol=1e-9,
            err_msg=f"u at ({x0}, {y0})",
        )


def test_hertz_circle_matches_closed_form():
    radius, force = 25.0, 1000.0
    solution = hertz_elliptic(0.5 / radius, 0.5 / radius, force, E_STAR)
    a = (3 * force * radius / (4 * E_STAR)) ** (1 / 3)
    assert_allclose([solution.semi_axis_x, solution.semi_axis_y], [a, a], rtol=1e-13)
    assert_allclose(solution.approach, a * a / radius, rtol=1e-13)
    assert_allclose(solution.max_pressure, 2 * a * E_STAR / (math.pi * radius), rtol=1e-13)


def test_hertz_paper_case_orientation_and_values():
    solution = hertz_elliptic(*PAPER_CURVATURES, 88960.0, E_STAR)
    # the major axis lies along y (larger radius); the paper's table: 4.318, 2.743, 3592, 0.166
    assert solution.semi_axis_y > solution.semi_axis_x
    assert_allclose(solution.semi_axis_y, 4.318, rtol=0.01)
    assert_allclose(solution.semi_axis_x, 2.743, rtol=0.01)
    assert_allclose(solution.max_pressure, 3592.3, rtol=0.005)
    assert_allclose(solution.approach, 0.166, rtol=0.005)
    # swapping the axes swaps the semi-axes only
    swapped = hertz_elliptic(*PAPER_CURVATURES[::-1], 88960.0, E_STAR)
    assert_allclose(
        [swapped.semi_axis_x, swapped.semi_axis_y],
        [solution.semi_axis_y, solution.semi_axis_x],
        rtol=1e-14,
    )
    # nearly circular bodies approach the circle continuously
    near = hertz_elliptic(0.01, 0.01 * (1 - 1e-9), 88960.0, E_STAR)
    circle = hertz_elliptic(0.01, 0.01, 88960.0, E_STAR)
    assert_allclose(near.max_pressure, circle.max_pressure, rtol=1e-8)


def test_hertz_traction_stress_is_hubers_field_on_the_axis_and_johnsons_on_the_surface():
    """The sliding sphere's oracle (quadrature of the point loads) without friction: on the axis
    Huber's closed form (reference.hertz_sphere_axis_stresses), on the surface inside the contact
    Johnson's (3.41) radial and hoop stresses (to 1e-6 of p0: the oracle takes the surface at a
    depth of 1e-7 a), on the axis to 1e-9; with friction mu p, the surface tractions themselves:
    sigma_zz = -p, tau_xz = -mu p."""
    from contactpetsc.reference import hertz_sphere_axis_stresses, hertz_traction_stress

    a, p0, nu = 1.3, 2000.0, 0.3
    for z in (0.05 * a, 0.48 * a, 1.7 * a):
        s = hertz_traction_stress(0.0, 0.0, z, a, p0, 0.0, nu)
        sigma_z, sigma_r, _ = hertz_sphere_axis_stresses(z, a, p0, nu)
        assert_allclose(s[[0, 1, 2]], [sigma_r, sigma_r, sigma_z], rtol=0, atol=1e-9 * p0)
        assert_allclose(s[3:], 0.0, atol=1e-9 * p0)
    r = 0.6 * a
    root = math.sqrt(1 - r * r / (a * a))
    outer = (1 - 2 * nu) / 3 * (a * a / (r * r)) * (1 - root**3)
    s = hertz_traction_stress(r, 0.0, 0.0, a, p0, 0.0, nu)
    assert_allclose(
        s[[0, 1, 2]],
        [p0 * (outer - root), p0 * (-outer - 2 * nu * root), -p0 * root],
        rtol=0,
        atol=1e-6 * p0,
    )
    s = hertz_traction_stress(-r, 0.2 * a, 0.0, a, p0, 0.4, nu)
    pressure = p0 * math.sqrt(1 - (r * r + 0.04 * a * a) / (a * a))
    assert_allclose(s[[2, 4]], [-pressure, -0.4 * pressure], rtol=0, atol=1e-6 * p0)
    with pytest.raises(ValueError, match="inside the contact"):
        hertz_traction_stress(1.01 * a, 0.0, 0.0, a, p0, 0.0, nu)


def test_sliding_sphere_edge_limit_extrapolates_the_von_mises_stress_of_the_oracle():
    """The trailing edge's limit (mu = 0.4): the values it uses are the von Mises stress of the
    oracle's field (subsurface.derived's formula, to 1e-12), they rise towards the edge, and the
    limit lies above them."""
    from contactpetsc.reference import hertz_traction_stress, sliding_sphere_edge_von_mises
    from contactpetsc.subsurface.derived import von_mises

    a, p0 = 1.0, 1000.0
    limit, values = sliding_sphere_edge_von_mises(a, p0, 0.4, 0.3, (1e-3, 1e-4, 1e-5), angles=96)
    direct = [
        float(
            von_mises(hertz_traction_stress(-(1 - eps) * a, 0.0, 0.0, a, p0, 0.4, 0.3, angles=96))
        )
        for eps in (1e-3, 1e-4, 1e-5)
    ]
    assert_allclose(values, direct, rtol=1e-12)
    assert values[0] < values[1] < values[2] < limit < 1.01 * values[2]


@pytest.mark.parametrize("mu", [0.2, 0.4])
def test_sliding_sphere_edge_limit_is_hamiltons_closed_form(mu):
    """Hamilton's (1983) surface stresses of the sliding sphere at the trailing edge (x = -a, y =
    0): sigma_x = p0 ((1 - 2 nu) / 3 + mu pi (4 + nu) / 8), sigma_y = p0 (-(1 - 2 nu) / 3 + 3 pi nu
    mu / 8), the rest 0; the oracle's extrapolated limit agrees to 3e-4 (its O(eps) remainder)."""
    from contactpetsc.reference import sliding_sphere_edge_von_mises

    nu, p0 = 0.3, 1000.0
    sx = p0 * ((1 - 2 * nu) / 3 + mu * math.pi * (4 + nu) / 8)
    sy = p0 * (-(1 - 2 * nu) / 3 + 3 * math.pi * nu * mu / 8)
    closed = math.sqrt(sx * sx - sx * sy + sy * sy)
    limit, _ = sliding_sphere_edge_von_mises(1.0, p0, mu, nu)
    assert abs(limit / closed - 1) < 3e-4, (limit, closed)
