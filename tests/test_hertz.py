"""The paper's Hertz case against the exact solution (issue acceptance 3 and 4)."""

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.solver import solve
from tests.helpers import hertz_scene

SELF = MPI.COMM_SELF


@pytest.mark.parametrize(
    "operator, linear_solver", [("dense", "direct"), ("dense", "gmres"), ("fft", "gmres")]
)
def test_paper_blanket_20x20(operator, linear_solver):
    result = solve(hertz_scene(n=20, operator=operator, linear_solver=linear_solver), comm=SELF)
    summary, reference = result.summary, result.summary.reference
    assert summary.solve.active_set_iterations <= 10, summary.solve.ksp_iterations_per_step
    assert reference.error_max_pressure < 5e-3, reference
    assert reference.error_approach < 1e-2, reference
    assert summary.normal.load_error < 1e-8


def test_fine_blanket_256x256():
    result = solve(hertz_scene(n=256, operator="fft"), comm=SELF)
    summary, reference = result.summary, result.summary.reference
    print(
        {key: value for key, value in reference.as_dict().items() if key.startswith("error")},
        summary.solve.active_set_iterations,
        summary.solve.ksp_iterations,
    )
    assert reference.error_max_pressure < 2e-4, reference
    assert reference.error_approach < 1e-4, reference
    assert reference.error_contact_area < 5e-3, reference
    assert summary.normal.load_error < 1e-8


def test_complementarity_on_a_blanket_much_larger_than_the_contact():
    # the blanket is 4 x 2.4 times the contact's extent: most patches separate
    result = solve(hertz_scene(n=64, size=20.0, operator="fft"), comm=SELF)
    summary = result.summary
    pressure, gap, contact = result.pressure, result.fields["gap"], result.contact
    assert summary.normal.load_error < 1e-8
    assert pressure.min() >= 0.0
    gap_scale = max(abs(result.approach), np.abs(result.fields["displacement"]).max())
    assert gap[~contact].min() >= -1e-9 * gap_scale, "a separated patch penetrates"
    assert np.abs(gap[contact]).max() <= 1e-8 * gap_scale, "a contact patch has a gap"
    assert np.all(pressure[~contact] == 0.0)
    assert summary.residuals.relative_complementarity < 1e-8
    assert summary.reference.error_max_pressure < 2e-2
