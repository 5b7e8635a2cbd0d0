"""Trimming the blanket to where contact is possible: the same answer, fewer unknowns."""

import dataclasses

import numpy as np
from mpi4py import MPI
from numpy.testing import assert_allclose

from contactpetsc.solver import solve
from tests.helpers import hertz_scene

SELF = MPI.COMM_SELF


def with_trim(scene, value):
    return dataclasses.replace(scene, solver=dataclasses.replace(scene.solver, trim=value))


def test_oversized_blanket_is_trimmed_with_the_same_answer():
    scene = hertz_scene(n=256, size=20.0, operator="fft", method="cg")
    trimmed, whole = (
        solve(with_trim(scene, "auto"), comm=SELF),
        solve(with_trim(scene, "none"), comm=SELF),
    )
    info = trimmed.summary.solve.trim
    assert info is not None and whole.summary.solve.trim is None
    assert info.patches < 0.5 * info.of
    assert info.approach_bound > trimmed.approach
    error = np.linalg.norm(trimmed.pressure - whole.pressure) / np.linalg.norm(whole.pressure)
    assert error < 1e-9, error
    np.testing.assert_array_equal(trimmed.contact, whole.contact)
    assert_allclose(trimmed.approach, whole.approach, rtol=1e-10)
    # the displacement and gap cover the whole blanket, not just the trimmed part
    assert_allclose(trimmed.fields["gap"], whole.fields["gap"], rtol=0, atol=1e-10 * whole.approach)
    assert (
        trimmed.summary.normal.load_error < 1e-12
        and trimmed.summary.residuals.relative_penetration < 1e-9
    )
    assert (
        trimmed.summary.reference.error_max_pressure == whole.summary.reference.error_max_pressure
        or abs(trimmed.summary.normal.max_pressure / whole.summary.normal.max_pressure - 1) < 1e-10
    )


def test_a_tight_blanket_is_not_trimmed():
    result = solve(hertz_scene(n=128, operator="fft", method="cg"), comm=SELF)
    assert result.summary.solve.trim is None
