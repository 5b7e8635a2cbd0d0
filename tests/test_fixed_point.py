"""The lagged-Cerruti fixed point for coupled sliding friction, against the active-set reference."""

import numpy as np
import pytest
from mpi4py import MPI
from scipy import ndimage

from contactpetsc.builders import RIGID, STEEL, build, hertz, rough_surface
from contactpetsc.errors import ConvergenceError
from contactpetsc.grid import Grid
from contactpetsc.influence import ContactKernel, make_operator
from contactpetsc.plan import make_plan
from contactpetsc.solver import solve

COMM = MPI.COMM_SELF
ALUMINIUM = {"young_modulus": 7.0e4, "poisson_ratio": 0.33}


def both(data, operator="fft"):
    """The scene solved by the fixed point and by the active set (symmetry off: the same
    unknowns)."""
    results = {}
    for method in ("fixed-point", "active-set"):
        data["solver"] = {"operator": operator, "method": method, "symmetry": "none"}
        results[method] = solve(build(data), comm=COMM)
    return results["fixed-point"], results["active-set"]


def assert_same(fast, reference, tolerance=1e-9):
    pressure = np.max(np.abs(fast.pressure - reference.pressure)) / np.max(
        np.abs(reference.pressure)
    )
    approach = abs(fast.approach - reference.approach) / abs(reference.approach)
    assert pressure < tolerance and approach < tolerance, (pressure, approach)
    assert (
        fast.summary.solve.method == "fixed-point"
        and reference.summary.solve.method == "active-set"
    )
    assert (
        fast.summary.normal.load_error < 1e-12
        and fast.summary.residuals.relative_penetration < 1e-9
    )
    return pressure


@pytest.mark.parametrize("n, operator", [(64, "fft"), (128, "fft"), (32, "dense")])
def test_hertz_sliding_on_a_rigid_body_matches_the_active_set(n, operator):
    fast, reference = both(
        hertz(n, body2=RIGID, friction={"coefficient": 0.5, "compare_frictionless": False}),
        operator,
    )
    assert_same(fast, reference)
    # the friction is really coupled: the pressure centre moved
    assert abs(fast.summary.normal.pressure_centre[0]) > 0.01 * fast.grid.patch_size_x


def test_dissimilar_elastic_bodies_sliding_at_30_degrees_with_mu_1():
    # the softer pair has a contact 25 % larger than steel on steel: a 14 mm blanket
    data = hertz(
        48,
        size=14.0,
        body1=STEEL,
        body2=ALUMINIUM,
        friction={"coefficient": 1.0, "sliding_direction": 30.0, "compare_frictionless": False},
    )
    fast, reference = both(data)
    assert_same(fast, reference)
    assert fast.summary.friction.k2 != 0.0


def test_rigid_body_on_either_side():
    """A rigid body 1 on an elastic body 2 flips K2's sign: the pressure shifts the other way."""
    shifts = []
    for bodies in ({"body1": RIGID, "body2": STEEL}, {"body1": STEEL, "body2": RIGID}):
        fast, reference = both(
            hertz(
                40,
                friction={
                    "coefficient": 0.4,
                    "sliding_direction": 200.0,
                    "compare_frictionless": False,
                },
                **bodies,
            )
        )
        assert_same(fast, reference)
        shifts.append(fast.summary.normal.pressure_centre)
    assert_allclose_signs(shifts)


def assert_allclose_signs(shifts):
    (x1, y1), (x2, y2) = shifts
    assert x1 * x2 < 0 and y1 * y2 < 0, shifts
    assert abs(abs(x1) - abs(x2)) < 1e-8 * abs(x1), shifts


def test_rough_surface_with_many_contact_spots():
    data = rough_surface(
        64,
        2e-3,
        radius_x=2000.0,
        radius_y=2000.0,
        force=2000.0,
        body2=RIGID,
        friction={"coefficient": 0.5, "sliding_direction": 75.0, "compare_frictionless": False},
    )
    fast, reference = both(data)
    spots = ndimage.label(fast.contact)[1]
    assert spots > 20, spots
    assert_same(fast, reference)


def test_auto_picks_the_fixed_point_for_coupled_friction_and_cg_without():
    coupled = build(
        hertz(64, body2=RIGID, friction={"coefficient": 0.5}, solver={"operator": "fft"})
    )
    plan = make_plan(coupled, COMM)
    assert (plan.method, plan.split_operator, plan.fallback) == ("fixed-point", True, "active-set")
    # mu = 0 or K2 = 0 (identical bodies): the frictionless CG, no Cerruti operator at all
    for friction in ({"coefficient": 0.0}, {"coefficient": 0.5}):
        plan = make_plan(build(hertz(64, friction=friction, solver={"operator": "fft"})), COMM)
        assert (plan.method, plan.split_operator) == ("cg", False), friction


def test_cerruti_part_alone_has_an_imaginary_spectrum_and_the_split_sum_is_the_coupled_operator():
    grid = Grid(24, 17, 4.0, 3.0)
    kernel = ContactKernel(2.76e-6, -0.9e-6, (np.cos(0.7), np.sin(0.7)))
    pressure = np.random.default_rng(5).uniform(0.0, 1000.0, grid.shape)
    coupled = make_operator("fft", grid, COMM, kernel).apply(pressure)
    split = make_operator("fft", grid, COMM, kernel, split=True)
    assert split.cerruti.spectrum.dtype == float and split.cerruti.work is split.normal.work
    dense = make_operator("dense", grid, COMM, kernel).apply(pressure)
    for result in (
        split.apply(pressure),
        make_operator("dense", grid, COMM, kernel, split=True).apply(pressure),
    ):
        assert np.max(np.abs(result - dense)) < 1e-12 * np.max(np.abs(dense))
    assert np.max(np.abs(coupled - dense)) < 1e-12 * np.max(np.abs(dense))
    # the skew part: p . N p = 0
    cerruti = split.cerruti.apply(pressure)
    assert abs(np.sum(pressure * cerruti)) < 1e-12 * np.sum(np.abs(pressure * cerruti))


def test_the_largest_physical_coupling_converges():
    """A rigid body on a nu = 0 half-space (|beta| = 0.5) with mu = 2: |K2/K1| = 1, still a
    contraction once Anderson-mixed (the spectrum of S^-1 N is imaginary)."""
    fast, reference = both(
        hertz(
            24,
            body1=RIGID,
            body2={"young_modulus": 2.099e5, "poisson_ratio": 0.0},
            friction={"coefficient": 2.0, "compare_frictionless": False},
        )
    )
    assert abs(fast.summary.friction.k2_over_k1) == pytest.approx(1.0)
    assert_same(fast, reference)


def test_no_contraction_falls_back_to_the_active_set_and_says_so():
    """|K2/K1| = 1.5 (mu = 3 on a nu = 0 half-space, beyond Coulomb's physical range): the map
    stalls."""
    data = hertz(
        24,
        body1=RIGID,
        body2={"young_modulus": 2.099e5, "poisson_ratio": 0.0},
        friction={"coefficient": 3.0, "compare_frictionless": False},
        solver={"operator": "fft"},
    )
    result = solve(build(data), comm=COMM)
    fallback = result.summary.solve.fallback
    assert fallback.source == "fixed-point" and fallback.to == "active-set", fallback
    assert "does not converge" in fallback.reason
    assert result.summary.solve.method == "active-set"
    data["solver"] = {"operator": "fft", "method": "active-set"}
    reference = solve(build(data), comm=COMM)
    assert np.max(np.abs(result.pressure - reference.pressure)) < 1e-9 * np.max(reference.pressure)
    # asked for explicitly, the fixed point says why it stopped instead
    data["solver"] = {"operator": "fft", "method": "fixed-point"}
    with pytest.raises(ConvergenceError, match="does not converge"):
        solve(build(data), comm=COMM)


def test_trimmed_coupled_solve_equals_the_whole_blanket():
    """Coupled friction on an oversized blanket: solved where contact is possible and embedded,
    exactly."""
    results = {}
    for trim in ("auto", "none"):
        data = hertz(
            256,
            size=20.0,
            body2=RIGID,
            solver={"operator": "fft", "trim": trim},
            friction={"coefficient": 0.5, "sliding_direction": 20.0, "compare_frictionless": False},
        )
        results[trim] = solve(build(data), comm=COMM)
    trimmed, whole = results["auto"], results["none"]
    assert trimmed.summary.solve.trim is not None and whole.summary.solve.trim is None
    assert trimmed.summary.solve.trim.patches < 0.5 * trimmed.grid.size
    assert trimmed.summary.solve.method == whole.summary.solve.method == "fixed-point"
    difference = np.max(np.abs(trimmed.pressure - whole.pressure)) / np.max(whole.pressure)
    assert difference < 1e-9 and abs(trimmed.approach - whole.approach) < 1e-9 * whole.approach, (
        difference
    )
    assert trimmed.summary.residuals.relative_penetration < 1e-9
