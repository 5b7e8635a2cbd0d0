"""The post-solve checks against an independent product (issue 25, item 4): an operator error cannot
pass.

The method's side is its own operator (dense, folded dense, FFT, singular
fast, with whatever the test does to it); the check's side is the route of
``solver/verify.route``: the direct sum of the kernel's offsets, the
whole-blanket FFT with direct sums at sampled patches, or the singular
table.  Each case says which.
"""

import dataclasses

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc import builders
from contactpetsc.errors import ConvergenceError
from contactpetsc.grid import RowLayout
from contactpetsc.influence import ContactKernel, make_operator
from contactpetsc.plan import make_plan
from contactpetsc.solver import domains, solve
from contactpetsc.solver.checks import final_checks
from contactpetsc.solver.verify import (
    AGREEMENT,
    Verification,
    direct_product,
    route,
    sampled_direct,
)
from tests.helpers import hertz_scene

RELATIVE = 1e-6  # the perturbation of one influence coefficient


def _perturb_self_coefficient(monkeypatch, operator_class):
    """Every ``operator_class`` built from now on has its self-coefficient at the patch of the
    largest gap's opposite (the blanket's centre) raised by ``RELATIVE`` relative:
    ``K_ii (1 + 1e-6)``."""
    original = operator_class.operator

    def operator(self):
        built = original(self)
        apply = built._apply
        layout = built.layout
        centre = (built.grid.nx // 2, built.grid.ny // 2)

        def perturbed(pressure, out):
            apply(pressure, out)
            if layout.row_start <= centre[0] < layout.row_start + layout.row_count:
                local = centre[0] - layout.row_start
                out[local, centre[1]] += (
                    RELATIVE * built.self_influence * pressure[local, centre[1]]
                )

        built._apply = perturbed
        return built

    monkeypatch.setattr(operator_class, "operator", operator)


@pytest.mark.parametrize(
    "operator, method, symmetry, expected_route",
    [
        ("fft", "cg", "none", "direct"),  # FFT method, direct-sum check
        ("fft", "active-set", "none", "direct"),
        # the dense matrix against sums of the offset table
        (
            "dense",
            "active-set",
            "none",
            "direct",
        ),
        # the folded quarter against the unfolded blanket
        (
            "dense",
            "active-set",
            "auto",
            "direct",
        ),
    ],
)
def test_a_perturbed_coefficient_in_the_methods_operator_fails_the_checks_naming_it(
    monkeypatch, operator, method, symmetry, expected_route
):
    scene = hertz_scene(
        n=24, operator=operator, method=method, extra_solver=f'symmetry = "{symmetry}"'
    )
    plan = make_plan(scene, MPI.COMM_SELF)
    assert route(scene, plan) == expected_route
    good = solve(scene, comm=MPI.COMM_SELF).summary.checks
    assert good.displacement.passed and good.displacement.value < 1e-14, good.displacement
    assert good.displacement.route == expected_route
    target = domains.MirrorReduced if plan.symmetry else domains.WholeBlanket
    _perturb_self_coefficient(monkeypatch, target)
    with pytest.raises(
        ConvergenceError,
        match=r"differs from the one recomputed on an independent route \(the "
        r"largest difference, relative\): the method's influence operator "
        rf"is wrong \(route {expected_route}\)",
    ):
        solve(scene, comm=MPI.COMM_SELF)


def test_the_sampled_route_catches_a_perturbed_fft_operator(monkeypatch):
    """Above the direct sum's size an FFT method is checked by direct sums at a lattice over the
    contact (each rank its rows' share), which catch a wrong coefficient of the method's FFT
    operator."""
    scene = hertz_scene(n=72, operator="fft", method="cg")
    plan = make_plan(scene, MPI.COMM_SELF)
    assert route(scene, plan) == "sampled"
    good = solve(scene, comm=MPI.COMM_SELF).summary.checks.displacement
    assert good.passed and good.value > 0.0, good  # the direct sums are not the FFT's bits
    _perturb_self_coefficient(monkeypatch, domains.WholeBlanket)
    with pytest.raises(ConvergenceError, match=r"route sampled"):
        solve(scene, comm=MPI.COMM_SELF)


@pytest.mark.parametrize("friction", [0.0, 0.4])
@pytest.mark.parametrize("spacing_y", ["uniform", "cosine"])
def test_the_direct_sum_equals_the_assembled_dense_product(friction, spacing_y):
    """The check's direct sum (offsets summed row by row) against the dense operator's assembled
    matrix, on a uniform and a graded blanket, with and without the Cerruti part: the same numbers
    to rounding."""
    from contactpetsc.grid import Grid

    grid = Grid(9, 7, 4.0, 3.0, spacing_y=spacing_y)
    kernel = ContactKernel(1e-5, -0.3e-5 * friction)
    pressure = np.random.default_rng(1).random(grid.shape)
    layout = RowLayout.for_comm(grid, MPI.COMM_SELF)
    dense = make_operator("dense", grid, MPI.COMM_SELF, kernel).apply(pressure)
    direct = direct_product(grid, MPI.COMM_SELF, layout, kernel, pressure)
    assert np.max(np.abs(direct - dense)) <= 1e-14 * np.max(np.abs(dense))
    if grid.is_uniform:
        points = [(0, 0), (4, 3), (8, 6), (2, 5)]
        sampled = sampled_direct(grid, MPI.COMM_SELF, layout, kernel, pressure, points)
        assert np.allclose(sampled, [dense[i, j] for i, j in points], rtol=1e-14, atol=0.0)


def test_the_sampled_singular_sums_equal_the_table_operator():
    """The singular-sampled route's exact integrals summed directly against the table operator (FFT
    along x of the same integrals' table) at a lattice of patches."""
    from contactpetsc.influence.singular import EdgeWeight, SingularFFTInfluence
    from contactpetsc.solver.verify import contact_lattice, sampled_singular

    scene = builders.build(builders.roller(12, 20, edge_elements="singular"))
    grid, kernel = scene.grid, make_plan(scene, MPI.COMM_SELF).kernel
    weight = EdgeWeight(scene.geometry.half_length, grid.y_edges)
    layout = RowLayout.for_comm(grid, MPI.COMM_SELF)
    unknown = np.random.default_rng(4).random(grid.shape)
    table = SingularFFTInfluence(grid, MPI.COMM_SELF, kernel, weight).apply(unknown)
    points = contact_lattice(grid, MPI.COMM_SELF, layout, np.ones(grid.shape, dtype=bool))
    assert len(points) == 25
    sampled = sampled_singular(grid, MPI.COMM_SELF, layout, kernel, weight, unknown, points)
    assert np.allclose(sampled, [table[i, j] for i, j in points], rtol=1e-12, atol=0.0)


def test_routes_of_each_kind_of_plan():
    """Which route checks which plan: never the method's own product."""
    cases = [
        (builders.hertz(24, solver={"operator": "dense"}), "direct"),
        (builders.hertz(72, solver={"operator": "dense", "symmetry": "none"}), "fft"),
        (builders.hertz(72, solver={"operator": "fft"}), "sampled"),
        (builders.roller(16, 32, edge_elements="singular", solver={"operator": "fft"}), "table"),
        (builders.roller(16, 32, edge_elements="singular", solver={"operator": "dense"}), "table"),
        (builders.roller(64, 256, edge_elements="singular"), "singular-sampled"),
        (builders.roller(16, 32, spacing_y="cosine"), "direct"),
    ]
    for data, expected in cases:
        scene = builders.build(data)
        assert route(scene, make_plan(scene, MPI.COMM_SELF)) == expected, (data["title"], expected)


def _verification(**values):
    base = {
        "route": "direct",
        "disagreement": 1e-16,
        "contact_gap": 1e-13,
        "penetration": 1e-13,
        "floor": 1e-15,
    }
    return Verification(**dict(base, **values))


@pytest.fixture(scope="module")
def summary():
    return solve(hertz_scene(n=8), comm=MPI.COMM_SELF).summary


@pytest.mark.parametrize("route_name", sorted(AGREEMENT))
def test_the_displacement_limit_holds_at_both_sides(summary, route_name):
    settings = hertz_scene(n=8).solver
    limit = AGREEMENT[route_name]
    inside = final_checks(
        summary, settings, False, _verification(route=route_name, disagreement=limit * (1 - 1e-9))
    )
    outside = final_checks(
        summary, settings, False, _verification(route=route_name, disagreement=limit * (1 + 1e-9))
    )
    assert inside.displacement.passed and not outside.displacement.passed
    assert outside.displacement.route == route_name


def test_the_contact_gap_limit_is_ten_rtol_unless_the_floor_is_above(summary):
    """10 rtol relative to the largest displacement (issue 25, item 4); a rounding floor above rtol
    raises it to ten floors, and only then."""
    settings = dataclasses.replace(hertz_scene(n=8).solver, rtol=1e-10)
    assert final_checks(
        summary, settings, False, _verification()
    ).contact_gap.limit == pytest.approx(1e-9)
    raised = final_checks(summary, settings, False, _verification(floor=3e-10)).contact_gap
    assert raised.limit == pytest.approx(3e-9)
    for value, passed in ((1e-9 * (1 - 1e-9), True), (1e-9 * (1 + 1e-9), False)):
        check = final_checks(summary, settings, False, _verification(contact_gap=value)).contact_gap
        assert check.passed is passed


def test_a_convergence_above_rtol_is_reported_with_a_warning():
    """rtol below the rounding of f + u - delta: the CG stops at the floor and the summary says
    so."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = solve(
            hertz_scene(n=24, operator="fft", method="cg", rtol=1e-17), comm=MPI.COMM_SELF
        )
    reached = result.steps[-1].residual
    assert reached > 1e-17
    assert any("above solver.rtol = 1.0e-17" in message for message in result.summary.warnings)
    quiet = solve(hertz_scene(n=24, operator="fft", method="cg"), comm=MPI.COMM_SELF)
    assert quiet.steps[-1].residual <= 1e-12 and not quiet.summary.warnings


def test_the_active_set_refines_until_the_largest_gap_is_within_rtol():
    """GMRES stops on the 2-norm of the residual: single gaps above rtol are solved again,
    tighter."""
    scene = builders.build(
        builders.roller(40, 80, spacing_y="cosine", solver={"method": "active-set"})
    )
    result = solve(scene, comm=MPI.COMM_SELF)
    assert result.steps[-1].counters["refinements"] >= 1
    assert result.summary.residuals.relative_contact_gap <= scene.solver.rtol
    assert result.summary.checks.contact_gap.value <= 10 * scene.solver.rtol
