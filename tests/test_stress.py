"""The reduced stress suite (contactpetsc.stability; the full one: scripts/stress.py)."""
import copy

from contactpetsc import stability
from tests.helpers import summary_with


def test_every_hard_case_is_right_or_a_clear_error():
    rows = stability.run_all(reduced=True, report=lambda line: None)
    failures = [f"{row['case']}: {'; '.join(row['problems'])}" for row in rows if row["status"] != "pass"]
    assert not failures, "\n".join(failures)


def test_the_checks_catch_a_wrong_answer():
    """The suite's checks must fail on a state that violates equilibrium, p >= 0 or complementarity."""
    result = stability.solve(stability.scene(n=16, method="active-set", operator="dense"), comm=stability.COMM)
    assert stability.residual_checks(result) == []
    for key, wrong, expected in (("load_error", 1e-6, "load error"), ("min_pressure", -1e-3, "negative pressure"),
                                 ("relative_penetration", 1e-6, "penetration"),
                                 ("relative_complementarity", 1e-6, "p*gap")):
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
    assert all(b > a for a, b in zip(conditions, conditions[1:])), conditions  # grows with the grid
    errors = [row["error_max_pressure"] for row in rows]
    assert all(b < a for a, b in zip(errors, errors[1:])), errors  # while the error keeps falling
    assert all(row["load_error"] < 1e-10 and row["penetration"] < 1e-8 for row in rows)


def test_the_suite_counts_silent_wrong_answers_apart():
    """A case whose solve returns a wrong answer is a silent failure; one that raises is a loud one; the full
    suite has at least 200 cases (issue 15)."""
    def wrong():
        return None, "", ["pressures differ by 1e-3"]

    def loud():
        raise RuntimeError("boom")

    original = stability.cases
    try:
        stability.cases = lambda reduced: [("right", lambda: (None, "", [])), ("wrong", wrong), ("loud", loud)]
        rows = stability.run_all(report=lambda line: None)
    finally:
        stability.cases = original
    assert stability.tally(rows) == (3, 1, 2, 1)
    assert stability.tally_line(rows) == "3 cases: 1 pass, 2 fail; silent wrong answers: 1"
    assert len(stability.cases(False)) >= 200


def test_the_launcher_is_the_one_of_this_processs_mpi():
    """The tests and the two-rank cases start jobs with the launcher of the MPI in use, not the plain mpiexec
    that Debian's alternatives hand to whichever MPI was installed last (issue 16's trap)."""
    from contactpetsc.envcheck import mpi_launcher

    found = {"mpiexec.mpich": "/usr/bin/mpiexec.mpich", "mpiexec.openmpi": "/usr/bin/mpiexec.openmpi",
             "mpiexec": "/usr/bin/mpiexec"}
    which = found.get
    assert mpi_launcher("MPICH Version: 4.0.2", {}, which) == "/usr/bin/mpiexec.mpich"
    assert mpi_launcher("Open MPI v4.1.4, package: Debian", {}, which) == "/usr/bin/mpiexec.openmpi"
    assert mpi_launcher("Intel(R) MPI Library 2021", {}, which) == "/usr/bin/mpiexec"
    assert mpi_launcher("MPICH Version: 4.0.2", {"CONTACTPETSC_MPIEXEC": "/opt/x/mpiexec"}, which) == "/opt/x/mpiexec"
    assert mpi_launcher("MPICH Version: 4.0.2", {}, {"mpiexec.hydra": "/h"}.get) == "/h"
