"""Steady rolling at a given pressure (issue 27, its numerics: contactpetsc.solver.rolling).

Each check is against an independent result: Kalker's table of the creep coefficients (his
linear theory, by another discretisation), Carter's closed form, the limit of full sliding, a
direct solve of the linear system, the dense operator against the FFT one."""

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.errors import ConvergenceError
from contactpetsc.grid import Grid, RowLayout
from contactpetsc.influence.tangential import TangentialInfluence
from contactpetsc.solver.rolling import SteadyRolling, Upwind, gmres, roll_to_force

SELF = MPI.COMM_SELF
# the blanket's side over the contact's
MARGIN = 1.15


def ellipse(n, a, b, nu=0.25, kind="fft", shear=1.0):
    """The operator on ``n x n`` patches around the ellipse of semi-axes ``a`` (along x, the
    rolling direction) and ``b``, and Hertz's pressure shape on it (peak 1)."""
    grid = Grid(n, n, 2 * a * MARGIN, 2 * b * MARGIN, 0.0, 0.0)
    operator = TangentialInfluence(kind, grid, SELF, shear, nu)
    x, y = grid.x[:, None], grid.y[None, :]
    pressure = np.sqrt(np.clip(1.0 - (x / a) ** 2 - (y / b) ** 2, 0.0, None))
    return operator, pressure.ravel()


def test_the_upwind_difference_and_its_inverse_are_exact():
    grid = Grid(12, 7, 1.2, 0.7, 0.0, 0.0)
    upwind = Upwind(RowLayout.for_comm(grid, SELF), SELF)
    v = np.random.default_rng(3).standard_normal((2, grid.size))
    u = upwind.inverse(v)
    assert np.allclose(upwind.difference(u), v, rtol=0, atol=1e-13)
    # (u_i - u_{i+1}) / h row by row, zero beyond the last row
    field = u.reshape(2, 12, 7)
    expected = (field - np.concatenate([field[:, 1:], np.zeros((2, 1, 7))], axis=1)) / 0.1
    assert np.allclose(upwind.difference(u).reshape(2, 12, 7), expected, rtol=0, atol=1e-12)


def test_the_nested_starts_interpolation_is_exact_for_linear_fields():
    """The coarse traction's bilinear interpolation (the rolling's nested start): a field linear
    in x and y on the coarse centres is the same linear field on the fine centres, but in the
    outermost rows and columns (the parent's own value: the blanket's sides); it preserves a
    constant, and each fine patch lies between its parent and that parent's neighbour."""
    from contactpetsc.solver.nested import coarse_level, interpolate

    grid = Grid(32, 24, 3.2, 2.4, 0.1, -0.2)
    layout = RowLayout.for_comm(grid, SELF)
    coarse_grid, coarse_layout = coarse_level(layout, SELF, coarsest=8)
    linear = 0.7 + 2.0 * coarse_grid.x[:, None] - 3.0 * coarse_grid.y[None, :]
    fine = interpolate(layout, coarse_layout, SELF, linear.ravel()).reshape(32, 24)
    expected = 0.7 + 2.0 * grid.x[:, None] - 3.0 * grid.y[None, :]
    assert np.allclose(fine[1:-1, 1:-1], expected[1:-1, 1:-1], rtol=0, atol=1e-12)
    assert not np.allclose(fine[0], expected[0])
    constant = interpolate(layout, coarse_layout, SELF, np.full(coarse_grid.size, 2.5))
    assert np.allclose(constant, 2.5, rtol=0, atol=1e-15)
    rough = np.random.default_rng(2).standard_normal(coarse_grid.size)
    values = interpolate(layout, coarse_layout, SELF, rough)
    assert values.min() >= rough.min() and values.max() <= rough.max()


def test_gmres_solves_a_nonsymmetric_system_as_a_direct_solve():
    rng = np.random.default_rng(5)
    matrix = np.eye(60) * 4 + rng.standard_normal((60, 60)) * 0.3
    rhs = rng.standard_normal(60)
    x, count = gmres(
        lambda v: matrix @ v,
        rhs,
        lambda v: v / 4,
        1e-12,
        lambda values: values,
        restart=15,
    )
    assert np.allclose(x, np.linalg.solve(matrix, rhs), rtol=0, atol=1e-10), count
    assert count > 15  # restarted


# Kalker's table (nu = 0.25): a/b -> C11, C22, C23
KALKER = {1.0: (4.12, 3.67, 1.47), 0.5: (3.62, 3.01, 0.929), 2.0: (5.10, 4.90, 2.62)}


@pytest.mark.parametrize("ratio", sorted(KALKER))
def test_full_stick_creep_coefficients_match_kalkers_table(ratio):
    """Linear theory: creepages so small against mu p that the whole contact sticks, a/h = 45
    along the rolling direction; in the convention of the traction on body 2 (the force body 1
    exerts) Fx = G c^2 C11 xi, Fy = G c^2 C22 eta + G c^3 C23 phi, c = sqrt(ab)."""
    a, b = 1.0, 1.0 / ratio
    operator, pressure = ellipse(104, a, b)
    bound = 1e9 * pressure
    c = np.sqrt(a * b)
    area = operator.grid.patch_area

    def force(creepage, spin=0.0):
        outcome = SteadyRolling(operator, bound, creepage, spin, rtol=1e-9).solve()
        assert outcome.stick[pressure > 0].all()
        return np.array(outcome.force), outcome

    fx, _ = force((1e-4, 0.0))
    fy, _ = force((0.0, 1e-4))
    fs, outcome = force((0.0, 0.0), spin=1e-4)
    measured = (fx[0] / (c**2 * 1e-4), fy[1] / (c**2 * 1e-4), fs[1] / (c**3 * 1e-4))
    assert np.allclose(measured, KALKER[ratio], rtol=0.02), measured
    # symmetric: no force across the creepage
    assert abs(fx[1]) < 1e-10 * abs(fx[0]) and abs(fy[0]) < 1e-10 * abs(fy[1])
    # the traction is the one summed: the force is its integral
    assert np.isclose(outcome.traction[1].sum() * area, fs[1], rtol=1e-12)


def test_the_creep_force_rises_monotonically_to_full_sliding():
    """Sphere, mu = 0.3: the force along the creepage grows with it, and at a creepage a hundred
    times saturation's the whole contact slides, |F| within 1e-3 of mu Fn."""
    operator, pressure = ellipse(48, 1.0, 1.0)
    mu = 0.3
    full = mu * pressure.sum() * operator.grid.patch_area
    # saturation's creepage by linear theory: G c^2 C11 xi = mu Fn = mu 2 pi a^2 p0 / 3
    saturation = mu * 2 * np.pi / 3 / 4.12
    forces = []
    for fraction in (0.05, 0.2, 0.5, 1.0, 2.0, 100.0):
        outcome = SteadyRolling(operator, mu * pressure, (fraction * saturation, 0.0)).solve()
        forces.append(outcome.force[0] / full)
    assert all(later > earlier for earlier, later in zip(forces, forces[1:], strict=False))
    assert 0.0 < forces[0] < 0.2 and abs(forces[-1] - 1.0) < 1e-3, forces
    assert not outcome.stick.any()


def carter_strip(per_a=40, nu=0.28, mu=0.3, p0=0.01, length=40.0):
    """Carter's plane case on a grid: a strip of Hertz line pressure (a = 1) ``length`` contact
    half-widths long, a/h = ``per_a`` across it, G = 1; the operator, ``mu p`` and the grid."""
    nx, hy = int(2.3 * per_a), 0.5
    ny = int(1.1 * length / hy)
    grid = Grid(nx, ny, nx / per_a, ny * hy, 0.0, 0.0)
    operator = TangentialInfluence("fft", grid, SELF, 1.0, nu)
    x, y = grid.x[:, None], grid.y[None, :]
    line = p0 * np.sqrt(np.clip(1.0 - x**2, 0.0, None))
    return operator, (mu * np.where(np.abs(y) < length / 2, line, 0.0)).ravel(), grid


def carters_traction(xs, mu, p0, ratio):
    """Carter's traction on body 2 (a = 1): mu p less the stick zone's term, the stick zone of
    half-width c = ratio at the leading edge (+x)."""
    c, centre = ratio, 1.0 - ratio
    inner = np.where(
        np.abs(xs - centre) < c, c * np.sqrt(np.clip(1 - ((xs - centre) / c) ** 2, 0, None)), 0
    )
    return mu * p0 * (np.sqrt(np.clip(1 - xs**2, 0, None)) - inner)


def check_carter_in_the_middle(outcome, grid, ratio, mu=0.3, p0=0.01):
    """In the middle of the length: the traction Carter's within 3 % (L2), the stick zone the 2c
    at the leading edge within two patches."""
    nx, ny = grid.nx, grid.ny
    traction = outcome.traction.reshape(2, nx, ny)[0, :, ny // 2]
    carter = carters_traction(grid.x, mu, p0, ratio)
    assert np.linalg.norm(traction - carter) / np.linalg.norm(carter) < 0.03
    h = grid.patch_size_x
    sticking = grid.x[outcome.stick.reshape(nx, ny)[:, ny // 2]]
    assert abs((sticking.max() - sticking.min() + h) - 2 * ratio) <= 2 * h
    assert abs(sticking.max() + h / 2 - 1.0) <= 2 * h  # at the leading edge (+x)
    return traction


def test_carter_in_the_middle_of_a_long_cylinder():
    """Carter's plane case, creepage control: 40 contact half-widths long, a/h = 40 (G 1,
    nu 0.28, mu 0.3), the creepage of a stick zone c = 0.6 a (CONTACT's guide case):
    xi = 2 (1 - nu) mu p0 (1 - c/a) / G (mu (a - c) / R).  In the middle the traction and the
    stick zone are Carter's (:func:`check_carter_in_the_middle`), the force mu Fn (1 - (c/a)^2)
    within 1 %."""
    nu, mu, p0, ratio = 0.28, 0.3, 0.01, 0.6
    operator, bound, grid = carter_strip()
    xi = 2 * (1 - nu) * mu * p0 * (1 - ratio)
    outcome = SteadyRolling(operator, bound, (xi, 0.0), rtol=1e-9).solve()
    traction = check_carter_in_the_middle(outcome, grid, ratio)
    force = traction.sum() / bound.reshape(grid.nx, grid.ny)[:, grid.ny // 2].sum()
    assert abs(force - (1 - ratio**2)) < 0.01 * (1 - ratio**2), force


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.64, 0.8])
def test_carter_under_force_control(fraction):
    """Force control on Carter's strip (40 half-widths, a/h = 40): the creep force F_x =
    fraction mu Fn given, the creepages found.  The force is met to 10 rtol mu Fn with no
    lateral creepage; the creepage is Carter's 2 (1 - nu) mu p0 (1 - c/a) / G (mu (a - c) / R)
    with c = a sqrt(1 - F_x / mu Fn) within 2 % (the strip's finite length and the grid take
    1.3-2.1 % of it at a/h 20-80, falling with both); in the middle the traction and the stick
    zone are Carter's."""
    nu, mu, p0 = 0.28, 0.3, 0.01
    operator, bound, grid = carter_strip()
    rolling = SteadyRolling(operator, bound, (0.0, 0.0), rtol=1e-9)
    full = rolling.saturation()
    outcome = roll_to_force(rolling, (fraction * full, 0.0), 1e-9)
    assert (
        abs(outcome.force[0] - fraction * full) <= 1e-8 * full
        and abs(outcome.force[1]) < 1e-8 * full
    )
    ratio = np.sqrt(1.0 - fraction)
    carter = 2 * (1 - nu) * mu * p0 * (1 - ratio)
    assert abs(outcome.creepage[0] / carter - 1.0) < 0.02, outcome.creepage
    assert abs(outcome.creepage[1]) < 1e-12 and 1 <= outcome.creepage_steps <= 8
    check_carter_in_the_middle(outcome, grid, ratio)


def test_the_force_derivative_is_the_creep_curves_slope():
    """``sensitivity`` (a GMRES solve with the Newton Jacobian at the converged traction) against
    central differences of the creep force between two converged solves, on an ellipse in
    partial slip with spin: within 1 % (its GMRES tolerance is 1e-3; the differences' step
    1e-3 of the creepage)."""
    operator, pressure = ellipse(32, 1.0, 0.7, nu=0.3)
    creepage, step = np.array([0.04, 0.02]), 4e-5
    rolling = SteadyRolling(operator, 0.4 * pressure, creepage, 0.01, rtol=1e-12)
    state = rolling.solve()
    assert state.stick.any() and not state.stick[pressure > 0].all()
    matrix, _ = rolling.sensitivity(state.traction[:, rolling.index])
    differences = np.zeros((2, 2))
    for j in (0, 1):
        forces = []
        for sign in (1, -1):
            rolling.set_creepage(creepage + sign * step * np.eye(2)[j])
            forces.append(np.array(rolling.solve().force))
        differences[:, j] = (forces[0] - forces[1]) / (2 * step)
    assert np.allclose(matrix, differences, rtol=0, atol=0.01 * np.abs(differences).max()), (
        matrix,
        differences,
    )


def test_force_control_with_spin_finds_the_creepages_creepage_control_confirms():
    """A sphere with spin, F = (0.3, -0.2) mu Fn given: both creepages found; a fresh solve at
    those creepages under creepage control (nested start, no warm start) gives the force within
    1e-7 mu Fn."""
    operator, pressure = ellipse(40, 1.0, 1.0)
    bound = 0.3 * pressure
    rolling = SteadyRolling(operator, bound, (0.0, 0.0), 0.05, rtol=1e-10)
    full = rolling.saturation()
    target = np.array([0.3, -0.2]) * full
    outcome = roll_to_force(rolling, target, 1e-10)
    fresh = SteadyRolling(operator, bound, outcome.creepage, 0.05, rtol=1e-10).solve()
    assert np.abs(np.array(fresh.force) - target).max() < 1e-7 * full
    assert outcome.creepage[0] > 0 and outcome.creepage[1] < 0


def test_force_control_at_or_beyond_saturation_is_refused():
    operator, pressure = ellipse(16, 1.0, 1.0)
    rolling = SteadyRolling(operator, 0.3 * pressure, (0.0, 0.0))
    with pytest.raises(ConvergenceError, match="saturated"):
        roll_to_force(rolling, (0.0, rolling.saturation()), 1e-8)


def test_dense_and_fft_operators_roll_alike():
    """Partial slip with spin on an ellipse: the dense operator's state equals the FFT one's to
    1e-10 (the products differ in their last bits only)."""
    states = []
    for kind in ("dense", "fft"):
        operator, pressure = ellipse(24, 1.0, 0.6, nu=0.3, kind=kind)
        rolling = SteadyRolling(operator, 0.4 * pressure, (0.05, 0.03), 0.02, rtol=1e-12)
        states.append(rolling.solve())
    dense, fft = states
    scale = np.abs(fft.traction).max()
    assert np.abs(dense.traction - fft.traction).max() <= 1e-10 * scale
    assert np.array_equal(dense.stick, fft.stick) and dense.stick.any() and not dense.stick.all()


def sphere_scene(
    n=96,
    creepage=(1e-6, 0.0),
    spin=0.0,
    mu=0.3,
    formats=("summary",),
    directory=None,
    force=None,
):
    """A steel sphere (R 100 mm, nu 0.25, both bodies alike: K2 = 0) rolling on a steel plane under
    1000 N: Hertz's a = 0.875 mm, a/h = 42 on n = 96; ``force`` (N) for force control."""
    from contactpetsc.scene import scene_from_dict

    steel = {"young_modulus": 210000.0, "poisson_ratio": 0.25}
    output = {"formats": list(formats)}
    if directory is not None:
        output["directory"] = str(directory)
    return scene_from_dict(
        {
            "title": "rolling sphere",
            "geometry": {"type": "quadratic", "radius_x": 100.0, "radius_y": 100.0},
            "materials": {"body1": dict(steel), "body2": dict(steel)},
            "load": {"normal_force": 1000.0},
            "blanket": {"patches_x": n, "patches_y": n, "size_x": 2.0, "size_y": 2.0},
            "friction": {"coefficient": mu, "regime": "rolling"},
            "rolling": {"spin": spin}
            | ({"creepage": list(creepage)} if force is None else {"force": list(force)}),
            "output": output,
        }
    )


def test_a_rolling_scene_reports_kalkers_coefficient_in_full_stick():
    """Through the pipeline: the frictionless pressure, then rolling on it; at a creepage a
    thousandth of saturation's the contact sticks but at its leading edge (where the pressure
    vanishes) and the summary's C11 (with Hertz's c) is Kalker's 4.12 within 2 %; at half
    saturation it reports none."""
    from contactpetsc.solver import solve

    result = solve(sphere_scene(creepage=(1e-6, 0.0)), comm=SELF)
    block = result.summary.rolling
    assert block.slip_patches <= 0.01 * block.stick_patches and block.iterations >= 1
    coefficients = block.creep_coefficients
    assert coefficients["semi_axes"] == "hertz"
    assert abs(coefficients["C11"] / 4.12 - 1.0) < 0.02, coefficients
    assert abs(coefficients["c"] - 0.875) < 0.01


def test_a_single_precision_krylov_basis_changes_no_answer(monkeypatch):
    """GMRES's basis in single precision (the default) against one in double (the other route:
    every projection in double): partial slip with spin at 96^2, solver.rtol 1e-12, the same
    traction to 1e-9 of its largest value and the same stick patches."""
    from contactpetsc.solver import rolling, solve

    assert rolling.BASIS == np.float32
    answers = []
    for basis in (np.float32, np.float64):
        monkeypatch.setattr(rolling, "BASIS", basis)
        answers.append(solve(sphere_scene(creepage=(5e-4, 0.0), spin=1e-4), comm=SELF))
    single, double = answers
    scale = np.abs(double.fields["traction_x"]).max()
    for name in ("traction_x", "traction_y"):
        assert np.abs(single.fields[name] - double.fields[name]).max() < 1e-9 * scale
    assert single.summary.rolling.stick_patches == double.summary.rolling.stick_patches
    # and about as many GMRES iterations (53 and 53 here)
    counts = [result.summary.rolling.linear_iterations for result in answers]
    assert counts[0] <= 1.1 * counts[1], counts


def test_the_step_after_a_start_from_zero_traction_is_not_forced_to_the_final_tolerance():
    """|F| / |q| is infinite at zero traction (a solve without a nested start): the second step
    has no reduction to judge by and gets the largest forcing tolerance, not the final one's
    floor 0.5 rtol / |F| (8e-13: 30 GMRES iterations on this sphere at 64^2, 74 in all; 46 now,
    the same 8 Newton steps)."""
    from contactpetsc.solver import solve
    from contactpetsc.solver.rolling import FORCING_LARGEST, _forcing

    assert _forcing(0.6, np.inf, FORCING_LARGEST, 1e-12) == FORCING_LARGEST
    assert _forcing(0.6, None, FORCING_LARGEST, 1e-12) == FORCING_LARGEST
    assert _forcing(1e-9, 1e-5, 1e-2, 1e-12) == pytest.approx(5e-4)  # the final tolerance's
    block = solve(sphere_scene(n=64, creepage=(5e-4, 0.0), spin=1e-4), comm=SELF).summary.rolling
    assert block.coarse_iterations == [] and block.linear_iterations <= 55, block


def test_a_rolling_scene_dissipates_where_it_slips_and_says_so_in_its_files(tmp_path):
    """Half saturation with spin: q . s >= 0 on every patch (friction dissipates) and zero where
    the contact sticks; the frictional power is its integral, the areas add up to the contact's,
    the creep force is along the creepage; the files carry slip_x in units of 1 (per rolled
    distance) and power_density in MPa."""
    import h5py

    from contactpetsc.io import write_result
    from contactpetsc.solver import solve

    scene = sphere_scene(
        creepage=(5e-4, 0.0), spin=1e-4, formats=("summary", "xdmf"), directory=tmp_path
    )
    result = solve(scene, comm=SELF)
    block = result.summary.rolling
    power = result.fields["power_density"]
    stick = result.fields["stick"] == 1.0
    assert np.all(power >= -1e-12 * power.max()) and np.all(power[stick] == 0.0)
    area = result.grid.patch_area
    assert np.isclose(block.frictional_power, power.sum() * area, rtol=1e-12)
    assert block.stick_patches + block.slip_patches == result.summary.normal.contact_patches
    assert 0 < block.stick_patches and block.force[0] > 0 and block.creep_coefficients is None
    assert 0.0 < block.residual <= scene.solver.rtol
    write_result(result)
    with h5py.File(tmp_path / "contact.h5") as stream:
        assert stream["fields/slip_x"].attrs["units"] == "1"
        assert stream["fields/power_density"].attrs["units"] == "MPa"


def test_a_rolling_scene_under_force_control_finds_its_creepage():
    """Through the pipeline, F = (150, 30) N (half saturation's 150 N along x) with spin: the
    summary says force control, its creepages and their Newton steps, and the force within
    1e-7 mu Fn; the scene rolled at those creepages (creepage control) transmits that force."""
    from contactpetsc.solver import solve

    target = np.array([150.0, 30.0])
    forced = solve(sphere_scene(n=48, force=target, spin=1e-4), comm=SELF).summary.rolling
    assert forced.control == "force" and forced.creepage_steps >= 2
    assert np.abs(np.array(forced.force) - target).max() < 1e-7 * 300.0
    assert forced.creepage[0] > 0 and forced.creepage_steps <= 8
    given = solve(sphere_scene(n=48, creepage=forced.creepage, spin=1e-4), comm=SELF)
    block = given.summary.rolling
    assert block.control == "creepage" and block.creepage_steps == 0
    assert np.abs(np.array(block.force) - target).max() < 1e-6 * 300.0


def test_carters_case_through_a_scene_under_force_control():
    """configs/rolling_carter.toml (a rigid roller 40 half-widths long with sharp ends, nu =
    0.4999, Fx = 0.64 mu Fn given; a/h = 40 at the middle): the creepage within 2 % of CONTACT's
    guide value mu (a - a')/R = 2.4e-4.  In the middle of the length (the ends carry more than
    their share: the middle's line load is 0.88 of the mean) Carter's solution for that slice's
    own load (a = sqrt(4 R P' / (pi E*)), the stick zone c = a - xi R / mu at the creepage found)
    gives the traction within 3 % (L2) and the stick zone's width within two patches, at the
    leading edge."""
    import os

    from contactpetsc.scene import load_scene
    from contactpetsc.solver import solve

    path = os.path.join(os.path.dirname(__file__), "..", "configs", "rolling_carter.toml")
    result = solve(load_scene(path, comm=SELF), comm=SELF)
    block, grid = result.summary.rolling, result.grid
    mu, radius, fn = 0.3, 500.0, 7156.0
    assert block.control == "force" and abs(block.force[0] - 0.64 * mu * fn) < 1e-6 * mu * fn
    xi = block.creepage[0]
    assert abs(xi / 2.4e-4 - 1.0) < 0.02, xi
    nx, ny = grid.nx, grid.ny
    j, h = ny // 2, grid.patch_size_x
    pressure = result.fields["pressure"].reshape(nx, ny)[:, j]
    line = pressure.sum() * h
    e_star = 85429.6 / (1.0 - 0.4999**2)
    a = np.sqrt(4 * radius * line / (np.pi * e_star))
    ratio = (a - xi * radius / mu) / a
    xs = grid.x / a
    carter = carters_traction(xs, mu, 2 * line / (np.pi * a), ratio)
    traction = result.fields["traction_x"].reshape(nx, ny)[:, j]
    assert np.linalg.norm(traction - carter) / np.linalg.norm(carter) < 0.03
    sticking = grid.x[result.fields["stick"].reshape(nx, ny)[:, j] == 1.0]
    assert abs((sticking.max() - sticking.min() + h) - 2 * ratio * a) <= 2 * h
    assert abs(sticking.max() + h / 2 - a) <= 2 * h


def roller_scene(nx=32, ny=64, slope=2e-3, operator="auto", force=None):
    """configs/rolling_roller.toml (the paper's rigid roller, crowned, sharp ends, rolling with
    creepage 1.5e-3) on ``nx x ny`` patches, tilted by ``slope``; ``force`` for force control."""
    import os
    import tomllib

    from contactpetsc.scene import scene_from_dict

    path = os.path.join(os.path.dirname(__file__), "..", "configs", "rolling_roller.toml")
    with open(path, "rb") as stream:
        data = tomllib.load(stream)
    data["blanket"].update(patches_x=nx, patches_y=ny)
    data["geometry"]["slope"] = slope
    data["solver"] = {"operator": operator}
    data["output"] = {"formats": ["summary"]}
    if force is not None:
        data["rolling"] = {"force": list(force)}
    return scene_from_dict(data)


def test_a_tilted_crowned_roller_rolls_alike_with_dense_and_fft_operators():
    """Issue 27, acceptance 3: the crowned roller tilted by 2e-3 (its contact shifted towards one
    sharp end: a lateral force and a spin moment) on 32 x 64 patches, both the normal and the
    rolling solve by the dense matrices and by the FFT operators: the tractions equal to 1e-10 of
    the largest, the stick zones alike."""
    from contactpetsc.solver import solve

    dense, fft = (solve(roller_scene(operator=kind), comm=SELF) for kind in ("dense", "fft"))
    assert (dense.summary.rolling.operator, fft.summary.rolling.operator) == ("dense", "fft")
    scale = np.hypot(fft.fields["traction_x"], fft.fields["traction_y"]).max()
    for name in ("traction_x", "traction_y"):
        assert np.abs(dense.fields[name] - fft.fields[name]).max() <= 1e-10 * scale, name
    assert np.array_equal(dense.fields["stick"] == 1.0, fft.fields["stick"] == 1.0)
    block = fft.summary.rolling
    assert block.spin_moment > 1e-3 * block.force[0] and 0 < block.stick_patches


def test_a_studys_rolling_quantities_leave_out_the_zeros_of_symmetry():
    """``convergence.quantities``: the creep force's components, the stick area and the
    frictional power of rolling; a lateral force and a spin moment that vanish by symmetry (the
    untilted roller) are round-off, left out; under force control the creepages found."""
    from contactpetsc.convergence import quantities
    from contactpetsc.solver import solve

    straight = quantities(solve(roller_scene(slope=0.0), comm=SELF).summary)
    assert {"rolling_force_x", "rolling_stick_area", "rolling_frictional_power"} <= set(straight)
    assert "rolling_force_y" not in straight and "rolling_spin_moment" not in straight
    tilted = quantities(solve(roller_scene(), comm=SELF).summary)
    assert "rolling_force_y" in tilted and "rolling_spin_moment" in tilted
    forced = quantities(solve(roller_scene(force=(2000.0, 0.0)), comm=SELF).summary)
    assert "rolling_creepage_x" in forced and "rolling_force_x" not in forced


def test_the_plan_names_the_rolling_method_and_memory_counts_it():
    from contactpetsc import memory, plan

    scene = sphere_scene()
    chosen = plan.make_plan(scene, SELF)
    assert chosen.tangential == plan.ROLLING_METHOD and chosen.coupling is None
    assert set(memory.TANGENTIAL_METHOD_BYTES) == {plan.TANGENTIAL_METHOD, plan.ROLLING_METHOD}
    assert "tangential" in memory.estimate(scene, chosen, 1).stages


def test_a_saturated_rolling_contact_says_so():
    """At a creepage a hundred times saturation's nothing sticks: the creep force is mu Fn
    within 1e-3 and the summary warns that the creepage saturates the contact."""
    from contactpetsc.solver import solve

    result = solve(sphere_scene(n=48, creepage=(0.1, 0.0)), comm=SELF)
    block = result.summary.rolling
    assert block.stick_patches == 0
    assert abs(np.hypot(*block.force) / (0.3 * 1000.0) - 1.0) < 1e-3
    assert any("no patch sticks in rolling" in text for text in result.summary.warnings)


def bentall_johnson(**changes):
    """configs/rolling_bentall_johnson.toml (aluminium on steel, a = 0.1 mm, R 25 mm, free
    rolling, fully coupled) with ``changes`` (``"table.key": value``), summary only."""
    import os
    import tomllib

    from contactpetsc.scene import scene_from_dict

    path = os.path.join(os.path.dirname(__file__), "..", "configs", "rolling_bentall_johnson.toml")
    with open(path, "rb") as stream:
        data = tomllib.load(stream)
    for key, value in changes.items():
        table, name = key.split(".")
        data[table][name] = value
    data["output"] = {"formats": ["summary"]}
    return scene_from_dict(data)


def test_bentall_johnsons_free_rolling_fully_coupled_is_contacts():
    """Dissimilar bodies rolling freely (F = 0), fully coupled, mu 0.05: the creepage that free
    rolling needs.  CONTACT (its 2-D mode, the same 2.5 um elements, Panagiotopoulos's process,
    CHI = 0: run here) gives -4.294e-4 (its guide, rolling the other way: +0.000429); ours in
    the middle third of a 320 half-widths long strip, on the same patches along x: within 2 %
    (measured -1.4 %: the strip's ends, -2.2 % at 160 half-widths).  Negative: the softer body
    1 turns faster.  The passes change the pressure (the traction's normal displacement): more
    than one is needed, and the force is met."""
    from contactpetsc.solver import solve

    result = solve(bentall_johnson(), comm=SELF)
    block = result.summary.rolling
    assert block.coupling == "full" and block.coupling_passes >= 3
    assert abs(block.creepage[0] / -4.294e-4 - 1.0) < 0.02, block.creepage
    assert np.hypot(*block.force) < 1e-6 * 0.05 * 518.4608
    assert 0 < block.stick_patches and 0 < block.slip_patches


def test_bentall_johnsons_closed_form_at_vanishing_friction():
    """mu = 1e-4, the pressure's tangential displacement in the slip but the traction's normal
    one left out (``coupling = "goodman"``, CONTACT's Johnson process, which its guide uses
    here): free rolling at Bentall and Johnson's xi = 0.457 kappa a / R, kappa = 2 beta =
    0.2877, that is 5.259e-4 in size, within 2 % (measured -1.2 %; -0.8 % on a strip twice as
    long).  Without the coupling the free-rolling creepage is zero: the pressure alone makes
    it."""
    from contactpetsc.solver import solve

    changes = {"friction.coefficient": 1e-4, "friction.coupling": "goodman"}
    block = solve(bentall_johnson(**changes), comm=SELF).summary.rolling
    assert block.coupling == "goodman" and block.coupling_passes is None
    assert abs(block.creepage[0] / -5.259e-4 - 1.0) < 0.02, block.creepage
    changes["friction.coupling"] = "decoupled"
    block = solve(bentall_johnson(**changes), comm=SELF).summary.rolling
    assert block.creepage[0] == 0.0 and np.hypot(*block.force) == 0.0


def dissimilar_sphere(kind, n=24):
    """A steel sphere (R 100 mm, 1000 N) rolling on aluminium at creepage 2e-4 with spin,
    fully coupled, operators ``kind``."""
    from contactpetsc.scene import scene_from_dict

    return scene_from_dict(
        {
            "title": "dissimilar rolling sphere",
            "geometry": {"type": "quadratic", "radius_x": 100.0, "radius_y": 100.0},
            "materials": {
                "body1": {"young_modulus": 210000.0, "poisson_ratio": 0.3},
                "body2": {"young_modulus": 70000.0, "poisson_ratio": 0.33},
            },
            "load": {"normal_force": 1000.0},
            "blanket": {"patches_x": n, "patches_y": n, "size_x": 3.0, "size_y": 3.0},
            "friction": {"coefficient": 0.3, "regime": "rolling", "coupling": "full"},
            "rolling": {"creepage": [2e-4, 1e-4], "spin": 2e-4},
            "solver": {"operator": kind},
            "output": {"formats": ["summary"]},
        }
    )


def test_coupled_rolling_alike_with_dense_and_fft_operators():
    """Fully coupled rolling of dissimilar bodies, every operator of both routes dense (the
    coefficients summed) or FFT (the padded circulants): the normal one, the tangential one, and
    the two Cerruti couplings; the pressures and tractions equal to 1e-10 of the largest."""
    from contactpetsc.solver import solve

    dense, fft = (solve(dissimilar_sphere(kind), comm=SELF) for kind in ("dense", "fft"))
    assert (dense.summary.rolling.operator, fft.summary.rolling.operator) == ("dense", "fft")
    assert dense.summary.rolling.coupling_passes >= 3
    for names in (("pressure",), ("traction_x", "traction_y")):
        scale = max(np.abs(fft.fields[name]).max() for name in names)
        for name in names:
            assert np.abs(dense.fields[name] - fft.fields[name]).max() <= 1e-10 * scale, name
    assert np.array_equal(dense.fields["stick"] == 1.0, fft.fields["stick"] == 1.0)
