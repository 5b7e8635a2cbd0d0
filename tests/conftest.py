"""Shared configuration of the tests: markers, set on the tests they describe.

* ``mpi``: the test starts an ``mpiexec`` job (the 2- and 4-rank runs of
  ``tests/mpi``, a command run on two ranks); ``-m "not mpi"`` leaves them
  out where no launcher is, ``-m mpi`` runs only them.
* ``slow``: about ten seconds or more on the 2-core machine of
  ``docs/benchmarks.md``; ``-m "not slow"`` is the quick pass.

The repository's root is ``tests.helpers.ROOT``.
"""

import inspect

import pytest

# the tests that take about ten seconds or more here (measured with --durations)
SLOW = {
    "test_mpi_suite",
    "test_every_hard_case_is_right_or_a_clear_error",
    "test_sliding_sphere_surface_maximum_within_2_percent_of_the_edge_limit_at_a_over_h_706",
    "test_an_interrupted_run_stops_every_rank_with_a_message",
    "test_bad_fields_through_the_command_line",
    "test_a_sweep_keeps_what_it_solved_when_a_run_fails",
    "test_fine_blanket_256x256",
}


def pytest_configure(config):
    config.addinivalue_line("markers", "mpi: the test starts an mpiexec job")
    config.addinivalue_line("markers", "slow: about ten seconds or more")


def _starts_mpiexec(item):
    ranks = getattr(item, "callspec", None) and item.callspec.params.get("ranks")
    if isinstance(ranks, int) and ranks > 1:
        return True
    try:
        source = inspect.getsource(item.function)
    except (OSError, TypeError):
        return False
    return "mpiexec(" in source or "mpi_launcher()" in source


def pytest_collection_modifyitems(items):
    for item in items:
        if _starts_mpiexec(item):
            item.add_marker(pytest.mark.mpi)
        if item.originalname in SLOW:
            item.add_marker(pytest.mark.slow)
