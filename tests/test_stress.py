"""The reduced stress suite (contactpetsc.studies.stress; the full one: ``contactpetsc stress``)."""

import copy
from itertools import pairwise

from contactpetsc.studies import stress as stability
from tests.helpers import summary_with


def test_every_hard_case_is_right_or_a_clear_error():
    rows = stability.run_all(reduced=True, report=lambda line: None)
    failures = [
        f"{row['case']}: {'; '.join(row['problems'])}" for row in rows if row["status"] != "pass"
    ]
    assert not failures, "\n".join(failures)


def test_the_checks_catch_a_wrong_answer():
    """The suite's checks must fail on a state that violates equilibrium, p >= 0 or
    complementarity."""
    result = stability.solve(stability.scene(n=16, route=stability.DENSE_AS), comm=stability.COMM)
    assert stability.residual_checks(result) == []
    for key, wrong, expected in (
        ("load_error", 1e-6, "load error"),
        ("min_pressure", -1e-3, "negative pressure"),
        ("relative_penetration", 1e-6, "penetration"),
        ("relative_complementarity", 1e-6, "p*gap"),
    ):
        broken = copy.copy(result)
        broken.summary = summary_with(result.summary, **{key: wrong})
        problems = stability.residual_checks(broken)
        assert any(expected in problem for problem in problems), (key, problems)
    # a pressure field 1e-6 away from the other is a difference the comparison reports
    other = copy.copy(result)
    other.fields = dict(result.fields, pressure=result.pressure * (1 + 1e-6))
    assert stability.compare(result, result, 1e-12, "same") == []
    assert stability.compare(other, result, 1e-8, "perturbed") != []


def test_accuracy_does_not_degrade_with_the_condition_number():
    rows = stability.condition_numbers((8, 16, 32))
    conditions = [row["condition"] for row in rows]
    assert all(b > a for a, b in pairwise(conditions)), conditions  # grows with the grid
    errors = [row["error_max_pressure"] for row in rows]
    assert all(b < a for a, b in pairwise(errors)), errors  # while the error keeps falling
    assert all(row["load_error"] < 1e-10 and row["penetration"] < 1e-8 for row in rows)


def test_the_suite_counts_silent_wrong_answers_apart():
    """A case whose solve returns a wrong answer is a silent failure; one that raises is a loud one;
    the full suite has at least 200 cases (issue 15)."""

    def wrong():
        return None, "", ["pressures differ by 1e-3"]

    def loud():
        raise RuntimeError("boom")

    original = stability.cases
    try:
        stability.cases = lambda reduced: [
            stability.Case("right", lambda: (None, "", [])),
            stability.Case("wrong", wrong),
            stability.Case("loud", loud),
        ]
        rows = stability.run_all(report=lambda line: None)
    finally:
        stability.cases = original
    assert stability.tally(rows) == (3, 1, 2, 1)
    assert (
        stability.tally_line(rows)
        == "3 cases (0 against exact solutions): 1 pass, 2 fail; silent wrong answers: 1"
    )
    assert len(stability.cases(False)) >= 200


def test_every_comparison_of_the_full_suite_takes_two_routes_and_60_cases_are_exact():
    """Issue 25, item 1: no case compares a solve with itself. From the two plans of every
    comparison of the full suite (no solve): the operator, method, mirror axes, trimming or ranks
    differ; and at least 60 cases are checked against an exact solution."""
    full = stability.cases(False)
    same = []
    for case in full:
        for pair in case.pairs() if case.pairs else []:
            first, second = (
                stability.planned_route(pair.first),
                stability.planned_route(pair.second, pair.second_ranks),
            )
            if first == second:
                same.append((case.name, pair.label, first))
    assert not same, same
    compared = [case for case in full if case.pairs]
    exact = [case for case in full if case.exact]
    assert len(compared) >= 130 and len(exact) >= 60, (len(compared), len(exact))
    assert all(case.pairs or case.exact or "edge" in case.name for case in full)


def test_the_route_check_sees_a_self_comparison():
    """The route comparison would catch the old suite's fault: "auto" resolving both sides alike."""
    made = stability.scene(n=16)
    assert stability.planned_route(made) == stability.planned_route(stability.scene(n=16))
    assert stability.planned_route(
        stability.scene(n=16, route=stability.FFT_CG)
    ) != stability.planned_route(made)


def test_the_launcher_is_the_one_of_this_processs_mpi():
    """The tests and the two-rank cases start jobs with the launcher of the MPI in use, not the
    plain mpiexec that Debian's alternatives hand to whichever MPI was installed last (issue 16's
    trap)."""
    from contactpetsc.envcheck import mpi_launcher

    found = {
        "mpiexec.mpich": "/usr/bin/mpiexec.mpich",
        "mpiexec.openmpi": "/usr/bin/mpiexec.openmpi",
        "mpiexec": "/usr/bin/mpiexec",
    }
    which = found.get
    assert mpi_launcher("MPICH Version: 4.0.2", {}, which) == "/usr/bin/mpiexec.mpich"
    assert mpi_launcher("Open MPI v4.1.4, package: Debian", {}, which) == "/usr/bin/mpiexec.openmpi"
    assert mpi_launcher("Intel(R) MPI Library 2021", {}, which) == "/usr/bin/mpiexec"
    assert (
        mpi_launcher("MPICH Version: 4.0.2", {"CONTACTPETSC_MPIEXEC": "/opt/x/mpiexec"}, which)
        == "/opt/x/mpiexec"
    )
    assert mpi_launcher("MPICH Version: 4.0.2", {}, {"mpiexec.hydra": "/h"}.get) == "/h"
