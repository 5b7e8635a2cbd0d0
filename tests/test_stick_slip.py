"""Stick and slip under a tangential load (issue 26): Cerruti's tangential coefficients, the
tangential operator, and the stick-slip solver against exact solutions.

The references and the routes they take:

- the coefficients against adaptive quadrature of the integrands (scipy.integrate.dblquad);
- the operator's FFT product against its dense matrix of the same coefficients;
- at ``nu = 0`` (tangential and normal kernels coincide) the Ciavarella-Jager identity
  ``q = mu [p(P) - p(P - Q/mu)]`` with both pressures from the *normal* solver (a constrained CG
  on the normal operator), exact on the same grid;
- Cattaneo-Mindlin's closed forms (shift, stick radius, traction) and CONTACT's guide case;
- a force-controlled solve against the shift-controlled solve at its shift; a force along y
  against the transposed solve along x.
"""

import math

import numpy as np
import pytest
from mpi4py import MPI
from numpy.testing import assert_allclose
from scipy.integrate import dblquad

from contactpetsc.builders import build, hertz, roller
from contactpetsc.grid import Grid, RowLayout
from contactpetsc.influence.kernels import TangentialKernel, boussinesq_patch, tangential_patch
from contactpetsc.influence.tangential import TangentialInfluence
from contactpetsc.materials import Material
from contactpetsc.reference import cattaneo_stick_radius, cattaneo_traction, mindlin_shift
from contactpetsc.solver import solve, stick_slip

SELF = MPI.COMM_SELF
INTEGRANDS = {
    "xx": lambda x, y: x * x / math.hypot(x, y) ** 3,
    "yy": lambda x, y: y * y / math.hypot(x, y) ** 3,
    "xy": lambda x, y: x * y / math.hypot(x, y) ** 3,
}


def _quadrature(integrand, ox, oy, a, b):
    """The patch integral by pieces that keep the singular point on their corners."""
    xs = sorted({ox - a, ox + a} | ({0.0} if abs(ox) < a else set()))
    ys = sorted({oy - b, oy + b} | ({0.0} if abs(oy) < b else set()))
    return sum(
        dblquad(lambda y, x: integrand(x, y), x0, x1, y0, y1, epsabs=1e-13, epsrel=1e-11)[0]
        for x0, x1 in zip(xs[:-1], xs[1:], strict=True)
        for y0, y1 in zip(ys[:-1], ys[1:], strict=True)
    )


@pytest.mark.parametrize("component", ["xx", "yy", "xy"])
@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.7, -0.3), (3.0, 2.0), (-1.9, 0.4)])
def test_tangential_coefficients_are_the_integrals_of_cerrutis_shapes(component, offset):
    a, b = 0.5, 0.35
    exact = _quadrature(INTEGRANDS[component], *offset, a, b)
    value = float(tangential_patch(component, *offset, a, b))
    assert value == pytest.approx(exact, rel=1e-9, abs=1e-12), (component, offset, value, exact)


def test_the_two_diagonal_shapes_sum_to_boussinesqs():
    ox, oy = np.meshgrid(np.linspace(-3, 3, 13), np.linspace(-2, 2, 9), indexing="ij")
    total = tangential_patch("xx", ox, oy, 0.4, 0.3) + tangential_patch("yy", ox, oy, 0.4, 0.3)
    assert_allclose(total, boussinesq_patch(ox, oy, 0.4, 0.3), rtol=1e-13)


def test_the_fft_operator_is_its_dense_matrix_and_symmetric():
    grid = Grid(11, 7, 2.2, 1.9, centre_x=0.2)
    fft = TangentialInfluence("fft", grid, SELF, 8.0e4, 0.3)
    dense = TangentialInfluence("dense", grid, SELF, 8.0e4, 0.3)
    rng = np.random.default_rng(4)
    q, r = rng.normal(size=(2, 2, grid.size))
    applied = fft.apply(q)
    assert_allclose(applied, dense.apply(q), rtol=0, atol=1e-13 * np.abs(applied).max())
    # <A q, r> = <q, A r>: the coupling block enters both rows
    assert np.vdot(applied, r) == pytest.approx(np.vdot(q, fft.apply(r)), rel=1e-13)
    # positive definite along a random direction
    assert np.vdot(applied, q) > 0
    assert fft.matvec_count == 2


def test_at_nu_zero_the_tangential_blocks_are_the_normal_kernel():
    kernel = TangentialKernel(8.0e4, 0.0, "xx")
    ox, oy = np.meshgrid(np.linspace(-2, 2, 5), np.linspace(-2, 2, 5), indexing="ij")
    assert_allclose(
        kernel(ox, oy, 0.3, 0.2), boussinesq_patch(ox, oy, 0.3, 0.2) / (math.pi * 8.0e4)
    )
    assert TangentialKernel(8.0e4, 0.0, "xy")(ox, oy, 0.3, 0.2).max() == 0.0


def _padded_table(kernel, grid):
    """The kernel at the padded circular offsets (index m: offset m h up to n, m - 2n beyond),
    evaluated point by point: the padded circulant's first column, built here independently of
    the operator's transforms."""
    nx, ny = grid.shape
    mx, my = np.arange(2 * nx), np.arange(2 * ny)
    ox = np.where(mx <= nx, mx, mx - 2 * nx) * grid.patch_size_x
    oy = np.where(my <= ny, my, my - 2 * ny) * grid.patch_size_y
    return kernel(-ox[:, None], -oy[None, :], grid.half_x, grid.half_y)


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_the_shifted_preconditioner_inverts_the_mean_padded_circulant(nu):
    """``precondition_shifted`` against numpy's full 2-D FFT of the padded tables: the inverse of
    ``(C_xx + C_yy) / 2 + c`` on the zero-padded field, restricted (the operator takes real
    transforms along y, pruned, and mpi4py-fft's transposes)."""
    grid = Grid(6, 5, 1.3, 1.1)
    operator = TangentialInfluence("fft", grid, SELF, 8.0e4, nu)
    shift = 3.0 * operator.diagonal[0]
    symbol = 0.5 * sum(
        np.fft.fft2(_padded_table(TangentialKernel(8.0e4, nu, part), grid)) for part in ("xx", "yy")
    )
    field = np.random.default_rng(7).normal(size=grid.shape)
    padded = np.zeros((2 * grid.nx, 2 * grid.ny))
    padded[: grid.nx, : grid.ny] = field
    expected = np.fft.ifft2(np.fft.fft2(padded) / (symbol + shift)).real[: grid.nx, : grid.ny]
    got = operator.precondition_shifted(field.ravel(), shift).reshape(grid.shape)
    assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    dense = TangentialInfluence("dense", grid, SELF, 8.0e4, nu)
    assert_allclose(
        dense.precondition_shifted(field.ravel(), shift),
        field.ravel() / (0.5 * sum(dense.diagonal) + shift),
    )


def test_the_preconditioners_level_weights_interpolate_and_sum_to_one():
    ratios = np.concatenate(([0.0], np.geomspace(1e-4, 1e6, 200)))
    coordinate = stick_slip.level_coordinate(ratios)
    levels = len(stick_slip.CURVATURE_LEVELS) + 1
    weights = [stick_slip.level_root(coordinate, j) ** 2 for j in range(levels)]
    last = stick_slip.CURVATURE_LEVELS[-1]
    within = ratios <= last
    assert_allclose(sum(weights)[within], 1.0, rtol=0, atol=1e-14)
    # each level's weight is 1 at its own curvature; beyond the last, Jacobi's c_last / c
    nodes = stick_slip.level_coordinate(np.array([0.0, *stick_slip.CURVATURE_LEVELS]))
    for j, node in enumerate(nodes):
        assert stick_slip.level_root(np.array([node]), j)[0] == pytest.approx(1.0)
    assert_allclose(weights[-1][~within], last / ratios[~within], rtol=1e-12)
    assert_allclose(sum(weights[:-1])[~within], 0.0, atol=1e-15)


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_the_row_norm_bound_bounds_every_rows_norm(nu):
    """The bound of ``max |A d| / |d|_2`` from the spectra (Parseval) against the dense rows'
    own 2-norms: never below them, and not loose by more than the padded table's extra terms."""
    grid = Grid(9, 7, 1.8, 1.5)
    fft = TangentialInfluence("fft", grid, SELF, 8.0e4, nu)
    dense = TangentialInfluence("dense", grid, SELF, 8.0e4, nu)
    rows = []
    for block, across in ((dense.xx, dense.xy), (dense.yy, dense.xy)):
        squares = np.sum(block.local_rows() ** 2, axis=1)
        if across is not None:
            squares = squares + np.sum(across.local_rows() ** 2, axis=1)
        rows.append(np.sqrt(squares.max()))
    largest = max(rows)
    assert dense.row_norm_bound == pytest.approx(largest, rel=1e-12)
    assert largest <= fft.row_norm_bound <= 1.5 * largest
    # the bound holds for a random traction
    d = np.random.default_rng(3).normal(size=(2, grid.size))
    assert np.abs(fft.apply(d)).max() <= fft.row_norm_bound * np.linalg.norm(d)


def _level_method(grid, comm=SELF, nu=0.3):
    operator = TangentialInfluence("fft", grid, comm, 8.0e4, nu)
    bound = np.ones(operator.layout.local_size)
    return stick_slip.StickSlipCG(operator, bound, force=(0.0, 0.0), nested=False)


def test_a_coarse_level_inverse_is_symmetric_positive_and_near_the_fine_one():
    """A level's inverse made on the halved blankets (``1/c - P H R``) against the same level on
    the patches' own blanket (``precondition_shifted``): symmetric to rounding, positive, and
    its Rayleigh quotients within a factor 2 of the fine inverse's for smooth and rough fields."""
    grid = Grid(64, 48, 3.2, 2.4)
    method = _level_method(grid)
    rng = np.random.default_rng(11)
    x, y = rng.normal(size=(2, grid.size))
    xs, ys = np.meshgrid(np.linspace(0, 1, grid.nx), np.linspace(0, 1, grid.ny), indexing="ij")
    smooth = (np.sin(3 * xs) * np.cos(2 * ys)).ravel()
    for level in (2, 3):
        chain = method._level_chain(level)
        assert len(chain) >= 1, level

        def inverse(values, level=level):
            out = np.array(values, dtype=float)
            method._level_inverse(out, level)
            return out

        assert np.vdot(inverse(x), y) == pytest.approx(np.vdot(x, inverse(y)), rel=1e-12)
        shift = stick_slip.CURVATURE_LEVELS[level - 1] * method.stiffness.mean()
        for field in (x, smooth):
            fine = np.vdot(field, method.operator.precondition_shifted(field, shift))
            quotient = np.vdot(field, inverse(field))
            assert 0.5 * fine < quotient < 2.0 * fine, (level, quotient / fine)


def test_the_lagged_displacement_changes_no_answer(monkeypatch):
    """The displacement carried with its error bound against one measured afresh after every
    step that moved the traction off its line (``LAG = 0``): the same state to the tolerance."""
    answers = []
    for lag in (stick_slip.LAG, 0.0):
        monkeypatch.setattr(stick_slip, "LAG", lag)
        scene, _ = sphere(48, 0.3, (30.0, 10.0))
        answers.append(solve(scene, comm=SELF))
    lagged, fresh = answers
    scale = np.abs(fresh.fields["traction_x"]).max()
    for name in ("traction_x", "traction_y"):
        assert np.abs(lagged.fields[name] - fresh.fields[name]).max() < 1e-9 * scale
    assert lagged.summary.tangential.shift == pytest.approx(fresh.summary.tangential.shift)
    assert lagged.summary.tangential.products < fresh.summary.tangential.products


def test_a_tolerance_below_the_rounding_floor_stops_there_and_says_so():
    """At ``solver.rtol = 1e-16`` the lagged displacement says "converged" and the one measured
    afresh does not, again and again (5.58e-16 each time on this sphere: it went on for 2000
    iterations and raised): the CG stops at its floor within a few rechecks, with the traction
    of the solve to 1e-12 (its own route: the same CG, stopped by the tolerance) and a warning
    naming the residual reached.  At 1e-12 no such warning."""
    import dataclasses

    answers = []
    for rtol in (1e-12, 1e-16):
        scene, _ = sphere(48, 0.3, (30.0, 10.0))
        settings = dataclasses.replace(scene.solver, rtol=rtol)
        answers.append(solve(dataclasses.replace(scene, solver=settings), comm=SELF))
    tight, floored = answers
    said = [text for text in floored.summary.warnings if "stick-slip CG stopped" in text]
    assert len(said) == 1 and "above solver.rtol = 1.0e-16" in said[0]
    assert not [text for text in tight.summary.warnings if "stick-slip CG stopped" in text]
    block = floored.summary.tangential
    assert 1e-16 < block.residual < 1e-13
    assert block.iterations < tight.summary.tangential.iterations + 30
    scale = np.abs(tight.fields["traction_x"]).max()
    for name in ("traction_x", "traction_y"):
        assert np.abs(floored.fields[name] - tight.fields[name]).max() < 1e-10 * scale


# -- scenes -----------------------------------------------------------------------------------


def sphere(
    n, nu, force, normal_force=100.0, mu=0.5, radius=10.0, modulus=2.1e5, span=2.4, **tangential
):
    """Two identical bodies (``nu``), a sphere of ``radius`` on a blanket of ``span`` contact
    radii."""
    body = {"young_modulus": modulus, "poisson_ratio": nu}
    estar = modulus / (2.0 * (1.0 - nu * nu))
    a = (3.0 * normal_force * radius / (4.0 * estar)) ** (1.0 / 3.0)
    data = hertz(
        n,
        size=span * a,
        radius_x=radius,
        radius_y=radius,
        force=normal_force,
        body1=body,
        body2=body,
        solver={"operator": "fft", "method": "cg", "rtol": 1e-12},
        friction={"coefficient": mu, "regime": "shift"}
        if force is not None or tangential
        else None,
    )
    if force is not None:
        data["tangential"] = {"force": list(force)}
    elif tangential:
        data["tangential"] = {key: list(value) for key, value in tangential.items()}
    return build(data), a


def frictionless(scene, normal_force):
    """The same bodies and blanket without friction at another load (the normal solver)."""
    import dataclasses

    from contactpetsc.scene import Friction

    return solve(
        dataclasses.replace(scene, normal_force=normal_force, friction=Friction(), tangential=None),
        comm=SELF,
    )


def test_ciavarella_jager_for_a_sphere_at_nu_zero():
    """At nu = 0 the traction is mu times the difference of two normal pressures."""
    mu, normal_force, ratio = 0.5, 100.0, 0.6
    scene, _ = sphere(64, 0.0, (ratio * mu * normal_force, 0.0), mu=mu)
    result = solve(scene, comm=SELF)
    smaller = frictionless(scene, normal_force * (1.0 - ratio))
    expected = mu * (result.pressure - smaller.pressure)
    traction = result.fields["traction_x"]
    error = np.abs(traction - expected).max() / np.abs(expected).max()
    assert error < 1e-8, f"Ciavarella-Jager: {error:.2e}"
    assert np.abs(result.fields["traction_y"]).max() == 0.0


def test_ciavarella_jager_for_a_crowned_roller_with_sharp_ends():
    """A rigid crowned roller on a nu = 0 half-space, decoupled: the same identity, with the
    constant edge elements of the sharp ends."""
    mu, ratio = 0.4, 0.5
    body2 = {"young_modulus": 2.1e5, "poisson_ratio": 0.0}
    data = roller(
        48,
        64,
        size_x=0.8,
        length=6.0,
        radius=5.0,
        crown_radius=200.0,
        force=2000.0,
        body2=body2,
        solver={"operator": "fft", "method": "cg", "rtol": 1e-12},
        friction={"coefficient": mu, "regime": "shift", "coupling": "decoupled"},
    )
    data["blanket"]["size_y"] = 6.0
    data["tangential"] = {"force": [ratio * mu * 2000.0, 0.0]}
    scene = build(data)
    result = solve(scene, comm=SELF)
    smaller = frictionless(scene, 2000.0 * (1.0 - ratio))
    expected = mu * (result.pressure - smaller.pressure)
    error = np.abs(result.fields["traction_x"] - expected).max() / np.abs(expected).max()
    assert error < 1e-8, f"Ciavarella-Jager, crowned roller: {error:.2e}"
    block = result.summary.tangential
    assert block.slip_patches > 0 and block.stick_patches > 0


@pytest.mark.parametrize("ratio", [0.2, 0.5, 0.9, 0.999])
def test_cattaneo_mindlin(ratio):
    """Identical bodies, nu = 0.3, a/h = 53: shift within 1 % of Mindlin's, the stick radius
    within two patches of Cattaneo's, the traction within 3 % (L2 over the contact); at 0.999 mu P
    too, where the stick circle is five patches across."""
    mu, normal_force, n = 0.5, 100.0, 128
    force = ratio * mu * normal_force
    scene, a = sphere(n, 0.3, (force, 0.0), normal_force=normal_force, mu=mu)
    h = scene.grid.patch_size_x
    assert a / h >= 40
    result = solve(scene, comm=SELF)
    block = result.summary.tangential
    body = Material(2.1e5, 0.3)
    shift = mindlin_shift(force, mu, normal_force, a, body, body)
    assert block.shift[0] == pytest.approx(shift, rel=0.01), (block.shift, shift)
    assert abs(block.shift[1]) < 1e-9 * shift
    assert block.force == pytest.approx([force, 0.0], abs=1e-9 * force)
    c = cattaneo_stick_radius(force, mu, normal_force, a)
    assert abs(math.sqrt(block.stick_area / math.pi) - c) < 2 * h, (block.stick_area, c)
    x, y = np.meshgrid(scene.grid.x, scene.grid.y, indexing="ij")
    p0 = 3 * normal_force / (2 * math.pi * a * a)
    exact = cattaneo_traction(np.hypot(x, y), a, c, mu, p0)
    error = np.linalg.norm(result.fields["traction_x"] - exact) / np.linalg.norm(exact)
    assert error < 0.03, f"traction L2 error {error:.3f}"
    # the slip patches carry mu p along +x, the stick ones less
    stick = result.fields["stick"]
    assert np.isnan(stick[~result.contact]).all()
    on_rim = (stick == 0.0) & result.contact
    assert_allclose(
        np.hypot(result.fields["traction_x"], result.fields["traction_y"])[on_rim],
        mu * result.pressure[on_rim],
        rtol=1e-12,
    )


@pytest.mark.parametrize("ratio", [0.9999, 0.99999])
def test_near_sliding_with_no_patch_sticking_converges_and_says_so(ratio):
    """Q within 1e-4 of mu P on a/h = 27: Cattaneo's stick circle (a (1 - Q/(mu P))^(1/3) < 0.6
    patch) holds no patch, every patch slips and the shift is the one at which the slip
    directions spread enough to carry the force.  The CG converges to rtol 1e-12 (it stalled at
    1e-9 when the shift's Newton iteration stopped at the rounding of its merit), the force is
    carried to 1e-12, every patch is on its rim, and the summary warns that the shift is the
    grid's."""
    mu, normal_force, n = 0.5, 100.0, 64
    force = ratio * mu * normal_force
    scene, a = sphere(n, 0.3, (force, 0.0), normal_force=normal_force, mu=mu)
    result = solve(scene, comm=SELF)
    block = result.summary.tangential
    assert block.stick_patches == 0 and block.residual <= 1e-12
    assert block.force == pytest.approx([force, 0.0], abs=1e-12 * force)
    contact = result.contact
    assert_allclose(
        np.hypot(result.fields["traction_x"], result.fields["traction_y"])[contact],
        mu * result.pressure[contact],
        rtol=1e-12,
    )
    assert any("no patch sticks" in message for message in result.summary.warnings)


def test_contacts_guide_case():
    """CONTACT's Cattaneo case (user guide: G 200 N/mm^2, nu 0.42, R 50 mm, a 1 mm, Fn 9.1954 N,
    mu 0.4, Fx = 7/8 mu Fn): Wx 0.00817 mm and p_max 4.3905 N/mm^2 within 0.5 %."""
    modulus = 2 * 200.0 * 1.42
    scene, a = sphere(128, 0.42, (7 / 8 * 0.4 * 9.1954, 0.0), 9.1954, 0.4, 50.0, modulus)
    assert a == pytest.approx(1.0, rel=1e-4)
    result = solve(scene, comm=SELF)
    assert result.summary.tangential.shift[0] == pytest.approx(0.00817, rel=0.005)
    assert result.summary.normal.max_pressure == pytest.approx(4.3905, rel=0.005)


def test_shift_control_reaches_the_force_controls_state():
    scene, _ = sphere(64, 0.3, (20.0, 5.0))
    by_force = solve(scene, comm=SELF)
    shift = by_force.summary.tangential.shift
    by_shift = solve(sphere(64, 0.3, None, shift=shift)[0], comm=SELF)
    block = by_shift.summary.tangential
    assert block.control == "shift"
    assert block.force == pytest.approx([20.0, 5.0], rel=1e-8)
    scale = np.abs(by_force.fields["traction_x"]).max()
    for name in ("traction_x", "traction_y"):
        difference = np.abs(by_shift.fields[name] - by_force.fields[name]).max()
        assert difference < 1e-8 * scale, (name, difference)


def test_a_force_along_y_is_the_transposed_force_along_x():
    along_x = solve(sphere(48, 0.3, (30.0, 0.0))[0], comm=SELF)
    along_y = solve(sphere(48, 0.3, (0.0, 30.0))[0], comm=SELF)
    scale = np.abs(along_x.fields["traction_x"]).max()
    assert_allclose(along_y.fields["traction_y"], along_x.fields["traction_x"].T, atol=1e-9 * scale)
    assert_allclose(along_y.fields["traction_x"], along_x.fields["traction_y"].T, atol=1e-9 * scale)
    assert along_y.summary.tangential.shift[1] == pytest.approx(
        along_x.summary.tangential.shift[0], rel=1e-9
    )


def test_dense_and_fft_tangential_solves_agree():
    """Dissimilar bodies, decoupled, a force at an angle: the dense blocks against the FFT's."""
    answers = []
    for operator in ("dense", "fft"):
        data = hertz(
            24,
            size=0.9,
            radius_x=10.0,
            radius_y=14.0,
            force=100.0,
            body1={"young_modulus": 7.0e4, "poisson_ratio": 0.33},
            body2={"young_modulus": 2.1e5, "poisson_ratio": 0.28},
            solver={"operator": operator, "method": "active-set", "rtol": 1e-13},
            friction={"coefficient": 0.4, "regime": "shift", "coupling": "decoupled"},
        )
        data["tangential"] = {"force": [20.0, 12.0]}
        answers.append(solve(build(data), comm=SELF))
    dense, fft = answers
    scale = np.abs(dense.fields["traction_x"]).max()
    for name in ("traction_x", "traction_y"):
        difference = np.abs(dense.fields[name] - fft.fields[name]).max()
        assert difference < 1e-10 * scale, (name, difference / scale)
    assert fft.summary.tangential.operator == "fft"
    assert dense.summary.tangential.operator == "dense"


def test_the_layout_of_the_tangential_operator_is_the_results():
    scene, _ = sphere(16, 0.3, (10.0, 0.0))
    operator = TangentialInfluence("fft", scene.grid, SELF, 8.0e4, 0.3)
    assert operator.layout == RowLayout.for_comm(scene.grid, SELF)


def test_the_contacts_box_gives_the_whole_blankets_traction():
    """The tangential problem is solved on the contact's bounding box; the traction vanishes
    outside the contact, so the whole blanket's problem (solved here directly) has the same
    answer."""
    from contactpetsc.materials import combined_poisson_ratio, combined_shear_modulus
    from contactpetsc.solver.stick_slip import StickSlipCG

    scene, _ = sphere(96, 0.3, (18.0, -6.0), span=4.0)
    result = solve(scene, comm=SELF)
    block = result.summary.tangential
    assert block.part is not None and block.part_patches < scene.grid.size, block.part
    operator = TangentialInfluence(
        "fft",
        scene.grid,
        SELF,
        combined_shear_modulus(scene.body1, scene.body2),
        combined_poisson_ratio(scene.body1, scene.body2),
    )
    whole = StickSlipCG(
        operator, 0.5 * result.pressure.ravel(), force=(18.0, -6.0), rtol=1e-12
    ).solve()
    scale = np.abs(whole.traction).max()
    for k, name in enumerate(("traction_x", "traction_y")):
        difference = np.abs(result.fields[name].ravel() - whole.traction[k]).max()
        assert difference < 1e-9 * scale, (name, difference / scale)
    assert_allclose(block.shift, whole.shift, rtol=1e-9)
    assert np.array_equal(result.fields["stick"].ravel() == 1.0, whole.stick)


# -- load histories ---------------------------------------------------------------------------


def mindlin_deresiewicz(q, branch, peak, limit, compliance):
    """Mindlin and Deresiewicz's shift at the tangential force ``q`` on a branch of the loop
    (``"load"`` from rest, ``"unload"`` from ``peak``, ``"reload"`` from ``-peak``);
    ``compliance`` is ``3 mu P (sum (2 - nu)/G) / (16 a)``."""

    def first(force):
        return compliance * (1.0 - (1.0 - force / limit) ** (2.0 / 3.0))

    if branch == "load":
        return first(q)
    top = first(peak)
    if branch == "unload":
        return top - 2.0 * first((peak - q) / 2.0)
    return -top + 2.0 * first((q + peak) / 2.0)


def test_mindlin_deresiewicz_loop():
    """Load to Q* = 0.7 mu P, unload to -Q*, reload to Q*, six steps each way: every step's shift
    within 1 % of the loop's amplitude of the closed form (the shift passes through zero), and the
    energy the unloading and reloading dissipate within 2 % of the loop's area."""
    from scipy.integrate import quad

    mu, normal_force, n = 0.5, 100.0, 96
    peak = 0.7 * mu * normal_force
    forces = (
        [("load", peak * k / 6) for k in range(1, 7)]
        + [("unload", peak - 2 * peak * k / 6) for k in range(1, 7)]
        + [("reload", -peak + 2 * peak * k / 6) for k in range(1, 7)]
    )
    scene, a = sphere(n, 0.3, None, normal_force=normal_force, mu=mu)
    assert a / scene.grid.patch_size_x >= 40
    data = hertz(
        n,
        size=2.4 * a,
        radius_x=10.0,
        radius_y=10.0,
        force=normal_force,
        body1={"young_modulus": 2.1e5, "poisson_ratio": 0.3},
        body2={"young_modulus": 2.1e5, "poisson_ratio": 0.3},
        solver={"operator": "fft", "method": "cg", "rtol": 1e-12},
        friction={"coefficient": mu, "regime": "shift"},
    )
    del data["load"]
    data["history"] = [
        {"normal_force": normal_force, "tangential_force": [q, 0.0]} for _, q in forces
    ]
    result = solve(build(data), comm=SELF)
    history = result.summary.history
    assert len(history) == len(forces)
    body = Material(2.1e5, 0.3)
    compliance = mindlin_shift(mu * normal_force * (1 - 1e-15), mu, normal_force, a, body, body)
    amplitude = mindlin_deresiewicz(peak, "load", peak, mu * normal_force, compliance)
    for step, (branch, q) in zip(history, forces, strict=True):
        exact = mindlin_deresiewicz(q, branch, peak, mu * normal_force, compliance)
        assert step.tangential.force[0] == pytest.approx(q, abs=1e-9 * peak)
        assert abs(step.tangential.shift[0] - exact) < 0.01 * amplitude, (branch, q, step)
    loop = quad(
        lambda q: (
            mindlin_deresiewicz(q, "unload", peak, mu * normal_force, compliance)
            - mindlin_deresiewicz(q, "reload", peak, mu * normal_force, compliance)
        ),
        -peak,
        peak,
    )[0]
    dissipated = sum(step.dissipated_energy for step in history[6:])
    assert dissipated == pytest.approx(loop, rel=0.02), (dissipated, loop)
    # loading from rest dissipates too, less than a half loop
    assert 0 < sum(step.dissipated_energy for step in history[:6]) < loop
    # the last state is the result's
    assert result.summary.tangential.shift == history[-1].tangential.shift


def test_the_displacement_check_passes_and_a_broken_operator_fails_it():
    """The post-solve check recomputes the traction's displacement by direct sums (not the FFT
    product the method used): 1e-12 for the right operator; a coupling block of the wrong sign
    fails it."""
    from contactpetsc.plan import make_plan
    from contactpetsc.solver.tangential import TangentialProblem

    scene, _ = sphere(48, 0.3, (30.0, 10.0))
    result = solve(scene, comm=SELF)
    check = result.summary.tangential.displacement_check
    assert check.route == "sampled" and check.passed and check.value < 1e-13, check
    problem = TangentialProblem(scene, make_plan(scene, SELF), result.layout, SELF, result.contact)
    outcome = problem.solve(result.pressure, force=(30.0, 10.0))
    assert problem.check(outcome).passed
    problem.operator.xy.spectrum *= -1.0  # the coupling block's sign flipped
    broken = problem.check(outcome)
    assert not broken.passed and broken.value > 1e-6, broken
