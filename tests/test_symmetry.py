"""Symmetry reduction: the same answer on a half or a quarter of the unknowns."""

import dataclasses

import numpy as np
import pytest
from mpi4py import MPI
from numpy.testing import assert_allclose

from contactpetsc.geometry import HeightMapGap
from contactpetsc.grid import Grid
from contactpetsc.solver import solve
from contactpetsc.symmetry import Reduction, mirror_axes
from tests.helpers import hertz_scene, roller_scene

SELF = MPI.COMM_SELF


def both(scene):
    def with_symmetry(value):
        return dataclasses.replace(scene, solver=dataclasses.replace(scene.solver, symmetry=value))

    return solve(with_symmetry("auto"), comm=SELF), solve(with_symmetry("none"), comm=SELF)


def assert_same(reduced, full, unknowns):
    assert reduced.summary.solve.symmetry.unknowns == unknowns
    assert full.summary.solve.symmetry is None
    error = np.linalg.norm(reduced.pressure - full.pressure) / np.linalg.norm(full.pressure)
    assert error < 1e-9, error
    np.testing.assert_array_equal(reduced.contact, full.contact)
    assert_allclose(reduced.approach, full.approach, rtol=1e-10)
    assert_allclose(
        reduced.fields["displacement"],
        full.fields["displacement"],
        rtol=1e-9,
        atol=1e-12 * np.abs(full.fields["displacement"]).max(),
    )
    assert reduced.summary.normal.load_error < 1e-12


@pytest.mark.parametrize(
    "nx, ny, linear_solver", [(20, 20, "gmres"), (21, 15, "gmres"), (16, 16, "direct")]
)
def test_quarter_blanket_gives_the_same_answer(nx, ny, linear_solver):
    reduced, full = both(hertz_scene(n=nx, ny=ny, linear_solver=linear_solver))
    assert_same(reduced, full, ((nx + 1) // 2) * ((ny + 1) // 2))


def test_one_axis_of_symmetry():
    # off-centre in x: symmetric in y only
    scene = hertz_scene(n=20)
    scene = dataclasses.replace(scene, geometry=dataclasses.replace(scene.geometry, origin_x=0.3))
    reduced, full = both(scene)
    assert reduced.summary.solve.symmetry.axes == ["y"]
    assert_same(reduced, full, 20 * 10)


def test_symmetric_height_map_and_roller_ends():
    scene = hertz_scene(n=24)
    grid = scene.grid
    x, y = np.meshgrid(grid.x, grid.y, indexing="ij")
    bumps = x**2 / 101.6 + y**2 / 203.2 + 1e-3 * np.cos(3 * x) * np.cos(2 * y)
    reduced, full = both(dataclasses.replace(scene, geometry=HeightMapGap(bumps)))
    assert_same(reduced, full, 144)
    # the roller with constant edge elements is symmetric in both axes too
    reduced, full = both(
        roller_scene(16, 12, operator="dense", extra_solver='method = "active-set"')
    )
    assert_same(reduced, full, 48)


def test_asymmetric_gap_is_not_reduced():
    scene = hertz_scene(n=20)
    scene = dataclasses.replace(
        scene, geometry=dataclasses.replace(scene.geometry, origin_x=0.1, origin_y=-0.2)
    )
    assert solve(scene, comm=SELF).summary.solve.symmetry is None
    values = np.arange(12.0)[:, None] * np.ones(12)
    assert mirror_axes(values) == ("y",)
    assert mirror_axes(values + values.T) == ()


def test_unfold_and_fold_are_consistent():
    for shape in ((6, 4), (7, 5)):
        reduction = Reduction(Grid(*shape, 1.0, 1.0), ("x", "y"))
        field = np.random.default_rng(1).random(reduction.grid.shape)
        whole = reduction.unfold(field)
        assert_allclose(whole, whole[::-1, ::-1])
        assert_allclose(reduction.restrict(whole), field)
        # folding ones counts the images
        assert_allclose(reduction.fold_columns(np.ones(shape)), reduction.multiplicity())
