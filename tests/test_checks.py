"""The checks of a solved state (issue 15): each reported in the summary, each failure an error
naming it."""

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.errors import ConvergenceError
from contactpetsc.solver import solve
from contactpetsc.solver.checks import check_final_state, final_checks
from tests.helpers import hertz_scene, summary_with

GOOD_VALUES = {
    "relative_penetration": 1e-13,
    "relative_contact_gap": 2e-13,
    "load_error": 1e-16,
    "min_pressure": 0.0,
    "max_pressure": 3500.0,
}


@pytest.fixture(scope="module")
def good():
    """A solved summary with the values of a good state (the checks read these)."""
    return summary_with(solve(hertz_scene(n=8), comm=MPI.COMM_SELF).summary, **GOOD_VALUES)


@pytest.mark.parametrize("method", ["cg", "active-set"])
def test_every_check_is_in_the_summary_of_a_converged_solve(method):
    result = solve(hertz_scene(n=32, operator="fft", method=method), comm=MPI.COMM_SELF)
    checks = result.summary.checks
    assert sorted(name for name, _ in checks.items()) == [
        "contact_gap",
        "displacement",
        "load_error",
        "min_pressure",
        "penetration",
        "resolution",
    ]
    assert all(check.passed for _, check in checks.items())
    assert all(check.value <= check.limit for name, check in checks.items() if name != "resolution")
    # a lower bound: patches across the contact
    assert checks.resolution.rows >= checks.resolution.limit
    # the checks measure the recomputed displacement (solver/verify.py), the residuals the method's
    # own
    assert checks.displacement.route == "direct"
    own = result.summary.residuals.relative_contact_gap
    assert abs(checks.contact_gap.value - own) <= 2 * checks.displacement.value + 1e-15
    assert checks.contact_gap.value <= 10 * result.scene.solver.rtol


@pytest.mark.parametrize(
    "name, key, value, words",
    [
        ("penetration", "relative_penetration", 1e-6, "penetrates"),
        ("contact_gap", "relative_contact_gap", 1e-6, "gap on the contact patches"),
        ("load_error", "load_error", 1e-3, "do not carry the normal force"),
        ("min_pressure", "min_pressure", -1.0, "a pressure is negative"),
    ],
)
def test_a_failed_check_is_an_error_naming_it(good, name, key, value, words):
    settings = hertz_scene(n=8).solver
    summary = summary_with(good, **{key: value})
    checks = final_checks(summary, settings, fallback_used=False)
    assert [item for item, check in checks.items() if not check.passed] == [name]

    class Solved:
        pass

    solved = Solved()
    solved.summary, solved.fallback_used, solved.steps = summary, False, []
    with pytest.raises(ConvergenceError, match=words):
        check_final_state(solved, settings)


def test_the_drop_only_fallback_above_the_tolerance_is_a_warning(good):
    settings = hertz_scene(n=8).solver
    summary = summary_with(good, relative_penetration=5 * settings.gap_tolerance)
    checks = final_checks(summary, settings, fallback_used=True)
    assert checks.penetration.passed and not checks.fallback_penetration.passed
    assert final_checks(good, settings, fallback_used=True).fallback_penetration.passed


def test_a_tied_maximum_is_located_by_a_rule_not_by_round_off():
    """Mirror points equal but for round-off (a symmetric scene): the first in row-major order,
    whichever is larger in the last bits; with ``near`` the tie nearest to that point; a real
    maximum wins."""
    from mpi4py import MPI

    from contactpetsc.results import TIE, _extreme_location

    x, y = np.array([-1.5, -0.5, 0.5, 1.5]), np.array([-1.0, 0.0, 1.0])
    for bump in (1.0, -1.0):
        values = np.zeros((4, 3))
        values[1, 0] = values[2, 2] = 100.0
        values[2, 2] += bump * 1e-3 * TIE * 100.0  # either mirror point larger by round-off
        top, at_x, at_y = _extreme_location(MPI.COMM_SELF, values, x, y)
        assert (at_x, at_y) == (-0.5, -1.0) and top == values.max()
        assert _extreme_location(MPI.COMM_SELF, values, x, y, near=(1.0, 1.0))[1:] == (0.5, 1.0)
    values[2, 2] = 100.0 * (1.0 + 10.0 * TIE)  # larger than the tolerance: the maximum itself
    assert _extreme_location(MPI.COMM_SELF, values, x, y)[1:] == (0.5, 1.0)


@pytest.mark.parametrize(
    "name, key",
    [
        ("penetration", "relative_penetration"),
        ("contact_gap", "relative_contact_gap"),
        ("load_error", "load_error"),
    ],
)
def test_each_limit_holds_at_both_sides(good, name, key):
    """Issue 25, item 6: a value just inside the limit passes, just outside fails (the failures
    above are far from the limits, so they did not test the limits themselves)."""
    settings = hertz_scene(n=8).solver
    limit = getattr(final_checks(good, settings, fallback_used=False), name).limit
    inside = getattr(
        final_checks(summary_with(good, **{key: limit * (1 - 1e-9)}), settings, False), name
    )
    outside = getattr(
        final_checks(summary_with(good, **{key: limit * (1 + 1e-9)}), settings, False), name
    )
    assert inside.passed and not outside.passed, (limit, inside, outside)


def test_the_smallest_pressure_limit_holds_at_both_sides(good):
    settings = hertz_scene(n=8).solver
    peak = good.normal.max_pressure
    limit = final_checks(good, settings, fallback_used=False).min_pressure.limit
    inside = final_checks(
        summary_with(good, min_pressure=-limit * peak * (1 - 1e-6)), settings, False
    )
    outside = final_checks(
        summary_with(good, min_pressure=-limit * peak * (1 + 1e-6)), settings, False
    )
    assert inside.min_pressure.passed and not outside.min_pressure.passed
