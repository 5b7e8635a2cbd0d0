"""Constrained conjugate gradients against the paper's active-set method."""
import dataclasses

import numpy as np
import pytest
from mpi4py import MPI
from numpy.testing import assert_allclose

from contactpetsc.geometry import HeightMapGap
from contactpetsc.solver import solve
from tests.helpers import hertz_scene

SELF = MPI.COMM_SELF


def assert_same_solution(cg, reference, rtol=1e-9):
    assert cg.summary["method"] == "cg" and reference.summary["method"] == "active-set"
    error = np.linalg.norm(cg.pressure - reference.pressure) / np.linalg.norm(reference.pressure)
    assert error < rtol, f"CG vs active set: relative pressure difference {error:.2e}"
    np.testing.assert_array_equal(cg.contact, reference.contact)
    assert_allclose(cg.approach, reference.approach, rtol=rtol)
    assert cg.summary["load_error"] < 1e-12
    assert cg.summary["relative_penetration"] < 1e-9 and cg.summary["min_pressure"] >= 0.0


@pytest.mark.parametrize("operator, n, ny", [("dense", 20, 20), ("fft", 64, 64), ("fft", 48, 31)])
def test_cg_matches_the_active_set_method(operator, n, ny):
    scenes = [hertz_scene(n=n, ny=ny, operator=operator, method=method)
              for method in ("cg", "active-set")]
    cg, reference = (solve(scene, comm=SELF) for scene in scenes)
    assert_same_solution(cg, reference)


def rough_scene(method, n=64, seed=7):
    """A nearly flat body with random roughness: tens of separate contact spots."""
    scene = hertz_scene(n=n, operator="fft", method=method, radius_x=2000.0, radius_y=2000.0, force=2000.0)
    rng = np.random.default_rng(seed)
    spectrum = rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))
    k = np.hypot(*np.meshgrid(np.fft.fftfreq(n), np.fft.fftfreq(n), indexing="ij"))
    spectrum *= np.where(k > 0, k, np.inf) ** -1.6
    rough = np.fft.ifft2(spectrum).real
    rough *= 2e-3 / rough.std()
    grid = scene.grid
    smooth = scene.geometry.gap(grid.x[:, None], grid.y[None, :])
    return dataclasses.replace(scene, geometry=HeightMapGap(smooth + rough))


def test_cg_matches_the_active_set_method_on_a_rough_surface():
    cg, reference = solve(rough_scene("cg"), comm=SELF), solve(rough_scene("active-set"), comm=SELF)
    assert_same_solution(cg, reference, rtol=1e-8)
    # many separate spots: count the connected contact clusters
    from scipy import ndimage

    clusters = ndimage.label(cg.contact)[1]
    assert clusters > 20, clusters


def test_cg_iterations_barely_grow_with_the_grid():
    results = {n: solve(hertz_scene(n=n, operator="fft", method="cg"), comm=SELF) for n in (128, 256, 512)}
    counts = {n: result.summary["iterations"] for n, result in results.items()}
    # 16 times the unknowns: at most 30 % more iterations (16, 17, 17 measured with the nested start)
    assert counts[512] <= 1.3 * counts[128], counts
    assert results[512].summary["coarse_iterations"][-1] > 0  # it did start from the 256 x 256 solution
    assert results[512].summary["reference"]["error_max_pressure"] < 1e-5
    unpreconditioned = solve(hertz_scene(n=256, operator="fft", method="cg",
                                         extra_solver='preconditioner = "none"'), comm=SELF)
    assert unpreconditioned.summary["iterations"] > 2 * counts[256]
    assert unpreconditioned.summary["reference"]["error_max_pressure"] < 1e-4


def test_auto_uses_cg_where_it_applies():
    assert solve(hertz_scene(n=16, method="auto", operator="fft"), comm=SELF).summary["method"] == "cg"
    direct = hertz_scene(n=16, method="auto", linear_solver="direct")
    assert solve(direct, comm=SELF).summary["method"] == "active-set"
    # a symmetric dense scene: the reduced (folded) problem, by the active set
    symmetric = solve(hertz_scene(n=16, method="auto"), comm=SELF).summary
    assert symmetric["method"] == "active-set" and symmetric["symmetry"]["unknowns"] == 64
