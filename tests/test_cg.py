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
    assert cg.summary.solve.method == "cg" and reference.summary.solve.method == "active-set"
    error = np.linalg.norm(cg.pressure - reference.pressure) / np.linalg.norm(reference.pressure)
    assert error < rtol, f"CG vs active set: relative pressure difference {error:.2e}"
    np.testing.assert_array_equal(cg.contact, reference.contact)
    assert_allclose(cg.approach, reference.approach, rtol=rtol)
    assert cg.summary.normal.load_error < 1e-12
    assert (
        cg.summary.residuals.relative_penetration < 1e-9
        and cg.summary.residuals.min_pressure >= 0.0
    )


@pytest.mark.parametrize("operator, n, ny", [("dense", 20, 20), ("fft", 64, 64), ("fft", 48, 31)])
def test_cg_matches_the_active_set_method(operator, n, ny):
    scenes = [
        hertz_scene(n=n, ny=ny, operator=operator, method=method) for method in ("cg", "active-set")
    ]
    cg, reference = (solve(scene, comm=SELF) for scene in scenes)
    assert_same_solution(cg, reference)


def rough_scene(method, n=64, seed=7):
    """A nearly flat body with random roughness: tens of separate contact spots."""
    scene = hertz_scene(
        n=n, operator="fft", method=method, radius_x=2000.0, radius_y=2000.0, force=2000.0
    )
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
    results = {
        n: solve(hertz_scene(n=n, operator="fft", method="cg"), comm=SELF) for n in (128, 256, 512)
    }
    counts = {n: result.summary.solve.iterations for n, result in results.items()}
    # 16 times the unknowns: at most 30 % more iterations (16, 17, 17 measured with the nested
    # start)
    assert counts[512] <= 1.3 * counts[128], counts
    # it did start from the 256 x 256 solution
    assert results[512].summary.solve.coarse_iterations[-1] > 0
    assert results[512].summary.reference.error_max_pressure < 1e-5
    unpreconditioned = solve(
        hertz_scene(n=256, operator="fft", method="cg", extra_solver='preconditioner = "none"'),
        comm=SELF,
    )
    assert unpreconditioned.summary.solve.iterations > 2 * counts[256]
    assert unpreconditioned.summary.reference.error_max_pressure < 1e-4


def test_auto_uses_cg_where_it_applies():
    assert (
        solve(hertz_scene(n=16, method="auto", operator="fft"), comm=SELF).summary.solve.method
        == "cg"
    )
    direct = hertz_scene(n=16, method="auto", linear_solver="direct")
    assert solve(direct, comm=SELF).summary.solve.method == "active-set"
    # a symmetric dense scene: the reduced (folded) problem, by the active set
    symmetric = solve(hertz_scene(n=16, method="auto"), comm=SELF).summary
    assert symmetric.solve.method == "active-set" and symmetric.solve.symmetry.unknowns == 64


def _hertz_in_units(unit, n=128, offset=0.0):
    """The paper's Hertz case with lengths in units of ``unit`` mm (forces in N, so moduli in N per
    unit^2), the gap as a height map with ``offset`` (in the unit) added: absolute heights."""
    from contactpetsc.builders import STEEL, build, hertz

    material = dict(STEEL, young_modulus=STEEL["young_modulus"] * unit**2)
    data = hertz(
        n,
        size=10.16 / unit,
        radius_x=50.8 / unit,
        radius_y=101.6 / unit,
        body1=material,
        body2=material,
        solver={"method": "cg", "operator": "fft"},
    )
    scene = build(data)
    if offset:
        grid = scene.grid
        heights = scene.geometry.gap(grid.x[:, None], grid.y[None, :]) + offset
        scene = dataclasses.replace(scene, geometry=HeightMapGap(heights))
    return scene


@pytest.mark.parametrize("unit", [1000.0, 1e-3], ids=["m", "um"])
def test_cg_takes_the_same_path_in_any_unit_of_length(unit):
    """Issue 15: the same scene in mm, m and µm takes the same iterations (nested start, Fourier
    preconditioner, re-entries) to the same field: every tolerance and step is relative."""
    mm, other = (solve(_hertz_in_units(u), comm=SELF) for u in (1.0, unit))
    assert other.summary.solve.iterations == mm.summary.solve.iterations
    assert other.summary.solve.coarse_iterations == mm.summary.solve.coarse_iterations
    # pressures in N per unit^2, displacements in the unit
    assert_allclose(other.pressure / unit**2, mm.pressure, rtol=0, atol=1e-10 * mm.pressure.max())
    assert_allclose(other.approach * unit, mm.approach, rtol=1e-10)
    np.testing.assert_array_equal(other.contact, mm.contact)


def test_cg_does_not_depend_on_a_constant_offset_of_the_heights():
    """Issue 15: a height map given as absolute heights (10 mm offset, µm deformations) takes the
    same iterations to the same pressure, and the approach shifts by the offset."""
    plain, offset = (
        solve(_hertz_in_units(1.0, offset=value), comm=SELF) for value in (1e-12, 10.0)
    )
    assert offset.summary.solve.iterations == plain.summary.solve.iterations
    assert_allclose(offset.pressure, plain.pressure, rtol=0, atol=1e-9 * plain.pressure.max())
    assert_allclose(offset.approach - 10.0, plain.approach, rtol=0, atol=1e-9 * abs(plain.approach))


def test_a_penetrating_point_reenters_with_a_positive_pressure_whatever_the_step():
    """Issue 15: re-entry gives a penetrating point outside the contact set the pressure -g / lambda
    (lambda the operator's Rayleigh quotient along the direction: a pressure with or without the
    preconditioner, positive; never -tau g, a gap in a pressure's place with the preconditioner and
    negative for tau < 0), and the iterate stays non-negative and carries the load. Issue 25, item
    6: the step and the re-entry factor come from the solver's own _step_length (the fix), checked
    against lambda from the assembled matrix, for a step of either sign."""
    from contactpetsc.influence import make_operator
    from contactpetsc.materials import elastic_constant_k1
    from contactpetsc.solver.cg import ConstrainedCG, _State, _Work

    scene = hertz_scene(n=16, operator="dense", method="cg")
    operator = make_operator(
        "dense", scene.grid, SELF, elastic_constant_k1(scene.body1, scene.body2)
    )
    matrix = operator.local_rows()
    gap = scene.geometry.gap(scene.grid.x[:, None], scene.grid.y[None, :]).ravel()
    solver = ConstrainedCG(operator, gap, scene.normal_force, scene.solver)
    pressure = np.where(np.arange(gap.size) % 3 == 0, 1.0, 0.0)
    contact = pressure > 0.0
    state = _State(contact, float(contact.sum()), 0.0, 1.0, 0.0, 0.0, 0.0)
    residual = np.linspace(-1e-3, 1e-3, gap.size)
    signs = []
    # a direction along the residual on the contact, or against it: tau > 0, tau < 0
    for sign in (
        1.0,
        -1.0,
    ):
        direction = np.where(contact, sign * residual, 0.0)
        # zero mean on the contact, as the CG keeps it
        direction[contact] -= direction[contact].mean()
        work = _Work(pressure.copy())
        work.residual[:], work.direction[:] = residual, direction
        tau, entry = solver._step_length(state, work, [])
        product = matrix @ direction
        rayleigh = (
            direction @ product - product[contact].sum() * direction.sum() / contact.sum()
        ) / (direction @ direction)
        assert_allclose(entry, 1.0 / rayleigh, rtol=1e-12)
        assert entry > 0.0
        signs.append(np.sign(tau))
        solver._advance(state, work, tau, {"conjugate": True}, entry)
        new = work.pressure
        assert np.all(new >= 0.0)
        assert (
            abs(new.sum() * operator.grid.patch_area - scene.normal_force)
            <= 1e-9 * scene.normal_force
        )
        entering = ~contact & (residual < 0.0) & (new > 0.0)
        assert entering.any()
        ratio = new[entering] / (-residual[entering] * entry)
        assert_allclose(ratio, ratio[0], rtol=1e-12)  # all rescaled by the same load factor
    assert signs == [1.0, -1.0], signs


def test_the_search_direction_has_zero_mean_on_the_contact_set():
    """Issue 15: the last direction masked to a changed contact set is projected to zero mean again,
    so that the step's denominator is t K t > 0 for the SPD operator."""
    from contactpetsc.influence import make_operator
    from contactpetsc.materials import elastic_constant_k1
    from contactpetsc.solver.cg import ConstrainedCG, _State, _Work

    scene = hertz_scene(n=12, operator="dense", method="cg")
    operator = make_operator(
        "dense", scene.grid, SELF, elastic_constant_k1(scene.body1, scene.body2)
    )
    gap = scene.geometry.gap(scene.grid.x[:, None], scene.grid.y[None, :]).ravel()
    solver = ConstrainedCG(operator, gap, scene.normal_force, scene.solver)
    rng = np.random.default_rng(2)
    contact = rng.uniform(size=gap.size) < 0.5
    work = _Work(np.where(contact, 1.0, 0.0))
    work.residual[:] = rng.normal(size=gap.size) * 1e-3
    work.direction[:] = rng.uniform(1.0, 2.0, size=gap.size)  # the last direction: all of one sign
    state = _State(contact, float(contact.sum()), 0.0, 1.0, 0.0, 0.0, 0.0)
    solver._search_direction(state, work, {"conjugate": True, "previous_g": 1e-9})
    direction = work.direction
    assert np.all(direction[~contact] == 0.0)
    assert abs(direction.sum()) <= 1e-12 * np.abs(direction).sum()


def test_a_failed_nested_start_falls_back_to_the_uniform_start(monkeypatch):
    """Issue 15: a coarse grid that does not converge does not abort the fine solve: it starts
    uniform, says so in the summary and converges to the same answer."""
    from contactpetsc.errors import ConvergenceError
    from contactpetsc.solver import cg

    nested = solve(hertz_scene(n=128, operator="fft", method="cg"), comm=SELF)
    assert nested.summary.solve.start == "nested"

    def fail(self, coarse_grid, coarse_gap):
        raise ConvergenceError(
            f"constrained CG did not converge on {coarse_grid.nx} x {coarse_grid.ny}", []
        )

    monkeypatch.setattr(cg.ConstrainedCG, "_solve_coarse", fail)
    uniform = solve(hertz_scene(n=128, operator="fft", method="cg"), comm=SELF)
    assert uniform.summary.solve.start.startswith(
        "uniform (the nested start failed: constrained CG did not converge on 64 x 64"
    )
    assert uniform.summary.solve.coarse_iterations == []
    assert_allclose(uniform.pressure, nested.pressure, rtol=0, atol=1e-8 * nested.pressure.max())


def test_heights_far_above_the_deformation_converge_at_the_rounding_floor():
    """Issue 15: with 1 m of absolute heights against ~0.1 mm of deformation no residual below eps *
    1000 mm can be measured; the CG stops at that floor (it ran 2000 iterations and failed) with the
    pressure to the precision double precision allows."""
    plain, offset = (
        solve(_hertz_in_units(1.0, n=48, offset=value), comm=SELF) for value in (1e-12, 1000.0)
    )
    assert offset.summary.solve.iterations < 3 * plain.summary.solve.iterations
    assert_allclose(offset.pressure, plain.pressure, rtol=0, atol=1e-7 * plain.pressure.max())
