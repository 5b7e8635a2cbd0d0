"""F_ij of eqs. (13)-(14) against brute-force numerical integration."""

from itertools import pairwise

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import dblquad

from contactpetsc.influence.kernels import boussinesq_antiderivative, boussinesq_patch

PATCHES = [(1.0, 1.0), (1.0, 10.0), (5.0, 0.5), (0.254, 0.0397)]


def integrate_patch(offset_x, offset_y, half_x, half_y):
    """int int dx dy / R over the patch, split so the singular point is a corner."""
    xs = sorted(
        {offset_x - half_x, offset_x + half_x} | ({0.0} if abs(offset_x) < half_x else set())
    )
    ys = sorted(
        {offset_y - half_y, offset_y + half_y} | ({0.0} if abs(offset_y) < half_y else set())
    )
    total = 0.0
    for x0, x1 in pairwise(xs):
        for y0, y1 in pairwise(ys):
            value, _ = dblquad(
                lambda y, x: 1.0 / np.hypot(x, y), x0, x1, y0, y1, epsabs=0.0, epsrel=1e-13
            )
            total += value
    return total


def offsets(half_x, half_y):
    return {
        "self": (0.0, 0.0),
        "inside, off-centre": (0.3 * half_x, -0.55 * half_y),
        "neighbour x": (2 * half_x, 0.0),
        "neighbour y": (0.0, -2 * half_y),
        "diagonal": (2 * half_x, 2 * half_y),
        "second ring": (-4 * half_x, 2 * half_y),
        "far": (30 * half_x, -17 * half_y),
        "very far": (-80 * half_x, 60 * half_y),
    }


@pytest.mark.parametrize("half_x, half_y", PATCHES)
def test_patch_coefficient_matches_numerical_integration(half_x, half_y):
    for name, (ox, oy) in offsets(half_x, half_y).items():
        expected = integrate_patch(ox, oy, half_x, half_y)
        assert_allclose(
            boussinesq_patch(ox, oy, half_x, half_y),
            expected,
            rtol=1e-9,
            err_msg=f"F at {name} offset ({ox}, {oy}) of a {2 * half_x} x {2 * half_y} patch",
        )


def test_patch_coefficient_is_even_and_swaps_axes():
    rng = np.random.default_rng(1)
    ox, oy = rng.uniform(-7, 7, 50), rng.uniform(-7, 7, 50)
    f = boussinesq_patch(ox, oy, 0.7, 1.9)
    assert_allclose(boussinesq_patch(-ox, oy, 0.7, 1.9), f, rtol=1e-13)
    assert_allclose(boussinesq_patch(ox, -oy, 0.7, 1.9), f, rtol=1e-13)
    assert_allclose(boussinesq_patch(oy, ox, 1.9, 0.7), f, rtol=1e-13)


def test_far_field_tends_to_point_load():
    # F -> S / r for a patch far away (S = 4AB), with an O((A/r)^2) correction
    half_x, half_y, r = 0.5, 0.25, 400.0
    assert_allclose(boussinesq_patch(r, 0.0, half_x, half_y), 4 * half_x * half_y / r, rtol=1e-5)


def test_antiderivative_matches_paper_f1_in_the_corner_sum():
    """Eq. (14)'s f1 = x log(R+y) + y log(R+x) gives the same corner sum where it is defined."""

    def f1(x, y):
        r = np.hypot(x, y)
        return x * np.log(r + y) + y * np.log(r + x)

    def corner_sum(g, ox, oy, a, b):
        return g(ox + a, oy + b) + g(ox - a, oy - b) - g(ox - a, oy + b) - g(ox + a, oy - b)

    for ox, oy in [(3.0, 2.0), (5.0, 7.0), (2.5, 1.5)]:
        assert_allclose(
            corner_sum(boussinesq_antiderivative, ox, oy, 1.0, 0.5),
            corner_sum(f1, ox, oy, 1.0, 0.5),
            rtol=1e-12,
        )
