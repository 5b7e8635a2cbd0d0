"""The normal-tangential coupling of dissimilar bodies under a shift (issue 26): the Cerruti
operators both ways, Goodman's approximation and the Panagiotopoulos process.

The references and the routes they take:

- the pressure's tangential displacement against Boussinesq's closed form of a point load's
  radial displacement, ``u_r = -(1 - 2 nu) P / (4 pi G r)`` (a formula, not the coefficients);
- the gap change of a traction and the pressure's tangential displacement are transposes
  (reciprocity of the one elastic energy), by dense matrices and FFT products;
- Spence's self-similar compression of an elastic sphere on a rigid plane (a normal ramp, no
  tangential force): the stick radius c/a = 0.5 at mu = 0.2986 (nu = 0; CONTACT's guide case),
  the central pressure 1.31 times Hertz's (its figure); decoupled, no traction at all;
- the fully coupled state recomputed with dense operators (the solve's FFT ones on one side,
  the dense matrices on the other): its gap complementary to its pressure with the traction's
  gap change in it, its stick patches without slip with the pressure's displacement in it;
- near sliding (Q = 0.9 mu P) the fully coupled pressure moves as the full-sliding solve's
  (the paper's coupled kernel, another solver) does.
"""

import math

import numpy as np
import pytest
from mpi4py import MPI
from numpy.testing import assert_allclose

from contactpetsc.builders import build, hertz
from contactpetsc.grid import Grid
from contactpetsc.influence.coupling import CouplingInfluence
from contactpetsc.influence.tangential import TangentialInfluence
from contactpetsc.materials import combined_poisson_ratio, combined_shear_modulus
from contactpetsc.solver import solve

SELF = MPI.COMM_SELF
SPENCE_MU = 0.2986
SPENCE_FORCE = (35.0 / 45.0) ** 3


def test_a_pressures_tangential_displacement_is_boussinesqs():
    """An elastic body 1 (G1 0.5, nu1 0) pressed by a load P on one patch against a rigid body 2:
    body 1's surface moves towards the load by P / (4 pi G1 r), so body 2's less body 1's is
    +P/(4 pi G1 r) along the radius, within the patch's (h/r)^2 against a point load."""
    grid = Grid(65, 65, 6.5, 6.5, 0.0, 0.0)
    kappa = 1.0 / (4.0 * math.pi * 0.5)
    for kind in ("fft", "dense"):
        coupling = CouplingInfluence(kind, grid, SELF, kappa)
        pressure = np.zeros(grid.size)
        pressure[32 * 65 + 32] = 1.0
        moved = coupling.tangential(pressure).reshape(2, 65, 65)
        for i in (40, 48, 64):
            r = (i - 32) * 0.1
            exact = grid.patch_area / (4.0 * math.pi * 0.5 * r)
            assert moved[0, i, 32] == pytest.approx(exact, rel=2e-5), (kind, r)
            assert moved[1, 32, i] == pytest.approx(exact, rel=2e-5), (kind, r)
            assert moved[0, 64 - i, 32] == pytest.approx(-exact, rel=2e-5), (kind, r)
            assert abs(moved[1, i, 32]) < 1e-12 * exact


def test_the_two_coupling_operators_are_transposes_and_dense_is_fft():
    grid = Grid(24, 17, 2.4, 1.7, 0.3, -0.2)
    rng = np.random.default_rng(7)
    dense = CouplingInfluence("dense", grid, SELF, 0.37)
    fft = CouplingInfluence("fft", grid, SELF, 0.37)
    pressure = rng.random(grid.size)
    traction = rng.standard_normal((2, grid.size))
    lift, moved = dense.normal(traction), dense.tangential(pressure)
    assert_allclose(fft.normal(traction), lift, rtol=0, atol=1e-12 * np.abs(lift).max())
    assert_allclose(fft.tangential(pressure), moved, rtol=0, atol=1e-12 * np.abs(moved).max())
    # <p, N q> = <q, N^T p>
    left, right = np.dot(pressure, lift), np.sum(traction * moved)
    assert left == pytest.approx(right, rel=1e-12)


def spence(n=64, steps=20, coupling="full", size=8.0, mu=SPENCE_MU):
    """Spence's compression: an elastic sphere (R 121.5 mm, G1 0.5 MPa, nu1 0) pressed on a rigid
    plane in ``steps`` states F_k = F (k/steps)^3 (the contact's radius grows evenly), no
    tangential force."""
    data = hertz(
        n,
        size=size,
        radius_x=121.5,
        radius_y=121.5,
        force=SPENCE_FORCE,
        body1={"young_modulus": 1.0, "poisson_ratio": 0.0},
        body2={"rigid": True},
        solver={"operator": "fft", "method": "cg", "rtol": 1e-12},
        friction={"coefficient": mu, "regime": "shift", "coupling": coupling},
    )
    del data["load"]
    data["history"] = [
        {"normal_force": SPENCE_FORCE * (k / steps) ** 3, "tangential_force": [0.0, 0.0]}
        for k in range(1, steps + 1)
    ]
    return build(data)


def test_spences_stick_radius_is_half_the_contacts():
    """c/a = 0.5 within 3 % at a/h = 41 (96^2, 24 states), the central pressure 1.31 times
    Hertz's p0 (CONTACT's guide, to its two decimals); every state converged its passes."""
    result = solve(spence(96, 24), comm=SELF)
    block, normal = result.summary.tangential, result.summary.normal
    radius = math.sqrt(block.stick_area / normal.contact_area)
    assert radius == pytest.approx(0.5, rel=0.03), radius
    assert math.sqrt(normal.contact_area / math.pi) / result.grid.patch_size_x > 40
    # Hertz: E* = E1 / (1 - nu1^2) = 1 MPa against the rigid plane
    a = (3.0 * SPENCE_FORCE * 121.5 / 4.0) ** (1.0 / 3.0)
    hertz_p0 = 3.0 * SPENCE_FORCE / (2.0 * math.pi * a * a)
    assert normal.max_pressure / hertz_p0 == pytest.approx(1.31, abs=0.01)
    for state in result.summary.history:
        assert state.tangential.coupling_passes >= 2
        assert state.tangential.coupling_change <= 1e-10
    assert abs(block.force[0]) < 1e-12 and abs(block.shift[0]) < 1e-12


def test_decoupled_spence_has_no_traction_and_goodman_sticks_more():
    """Decoupled, the pressure moves nothing tangentially: q = 0 and every patch sticks. Goodman's
    approximation (the pressure's displacement, not the traction's) slips, with a larger stick
    zone than the coupled one (its pressure is Hertz's, lower at the centre)."""
    decoupled = solve(spence(64, 8, "decoupled"), comm=SELF)
    assert np.abs(decoupled.fields["traction_x"]).max() == 0.0
    assert decoupled.summary.tangential.slip_patches == 0
    goodman = solve(spence(64, 8, "goodman"), comm=SELF)
    full = solve(spence(64, 8, "full"), comm=SELF)
    assert goodman.summary.tangential.slip_patches > 0
    assert goodman.summary.tangential.stick_area > 1.2 * full.summary.tangential.stick_area
    assert goodman.summary.normal.max_pressure == decoupled.summary.normal.max_pressure


def rigid_sphere(n, nu, ratio, coupling, size=0.5):
    """A rigid sphere (R 10 mm) pressed by 100 N on a half-space (E 210 GPa, ``nu``), mu 0.4,
    under a force ``ratio`` mu P along x from rest."""
    data = hertz(
        n,
        size=size,
        radius_x=10.0,
        radius_y=10.0,
        force=100.0,
        body1={"rigid": True},
        body2={"young_modulus": 2.1e5, "poisson_ratio": nu},
        solver={"operator": "fft", "method": "cg", "rtol": 1e-12},
        friction={"coefficient": 0.4, "regime": "shift", "coupling": coupling},
    )
    data["tangential"] = {"force": [ratio * 0.4 * 100.0, 0.0]}
    return data


def _dense(scene, grid):
    body1, body2 = scene.body1, scene.body2
    tangential = TangentialInfluence(
        "dense",
        grid,
        SELF,
        combined_shear_modulus(body1, body2),
        combined_poisson_ratio(body1, body2),
    )
    from contactpetsc.influence import make_operator
    from contactpetsc.materials import coupling_compliance, elastic_constant_k1

    normal = make_operator("dense", grid, SELF, elastic_constant_k1(body1, body2))
    coupling = CouplingInfluence("dense", grid, SELF, coupling_compliance(body1, body2))
    return normal, tangential, coupling


def test_the_coupled_state_solves_the_coupled_problem():
    """A rigid sphere on a nu = 0.1 half-space shifted by Q = 0.6 mu P from rest, fully coupled
    (FFT operators), recomputed with the dense matrices: the gap ``f + K p + N q - delta`` is
    non-negative and zero where p > 0 (1e-9 of the approach), the stick patches do not slip
    (``A q + N^T p = W`` to 1e-8 of the shift) and the slip patches' traction is mu p along their
    slip."""
    scene = build(rigid_sphere(48, 0.1, 0.6, "full"))
    result = solve(scene, comm=SELF)
    block = result.summary.tangential
    assert block.coupling_passes > 2 and block.stick_patches > 0 and block.slip_patches > 0
    normal, tangential, coupling = _dense(scene, result.grid)
    pressure = result.pressure.ravel()
    traction = np.array([result.fields["traction_x"].ravel(), result.fields["traction_y"].ravel()])
    geometric = result.fields["initial_gap"].ravel()
    gap = geometric + normal.apply(pressure).ravel() + coupling.normal(traction)
    gap -= result.summary.normal.approach
    scale = result.summary.normal.approach
    assert gap.min() > -1e-9 * scale
    assert np.abs(gap[pressure > 0]).max() < 1e-9 * scale
    relative = tangential.apply(traction) + coupling.tangential(pressure)
    shift = np.array(block.shift)
    stick = result.fields["stick"].ravel() == 1.0
    assert np.abs(relative[:, stick] - shift[:, None]).max() < 1e-8 * abs(shift[0])
    slip = result.fields["stick"].ravel() == 0.0
    direction = shift[:, None] - relative[:, slip]
    bound = 0.4 * pressure[slip]
    assert_allclose(np.hypot(*traction[:, slip]), bound, rtol=1e-12)
    cosine = np.sum(direction * traction[:, slip], axis=0) / (
        np.hypot(*direction) * np.hypot(*traction[:, slip])
    )
    assert cosine.min() > 1 - 1e-6


def test_near_sliding_the_coupled_pressure_moves_as_the_sliding_one():
    """Q = 0.9 mu P along x (a rigid sphere on a nu = 0 half-space, mu 0.4, |beta| 0.5): the
    pressure's centre moves against x as in full sliding along x (the paper's coupled kernel,
    solved by another method), by 85 to 100 % of its shift (the stick zone, 2 % of the
    contact, still holds some traction back)."""
    common = {
        "size": 0.5,
        "radius_x": 10.0,
        "radius_y": 10.0,
        "force": 100.0,
        "body1": {"rigid": True},
        "body2": {"young_modulus": 2.1e5, "poisson_ratio": 0.0},
        "solver": {"operator": "fft", "rtol": 1e-12},
    }
    sliding = solve(build(hertz(64, friction={"coefficient": 0.4}, **common)), comm=SELF)
    data = hertz(64, friction={"coefficient": 0.4, "regime": "shift"}, **common)
    data["tangential"] = {"force": [0.9 * 0.4 * 100.0, 0.0]}
    shifted = solve(build(data), comm=SELF)
    moved = shifted.summary.normal.pressure_centre[0]
    reference = sliding.summary.normal.pressure_centre[0]
    assert reference < 0.0
    assert 0.85 < moved / reference <= 1.0, (moved, reference)


@pytest.mark.parametrize("coupling", ["goodman", "decoupled"])
def test_a_force_near_sliding_is_carried_with_no_patch_sticking(coupling):
    """Q = 0.99 mu P of dissimilar bodies: with Goodman's approximation no patch sticks on this
    grid (the stick zone is below a patch), the force is found by the shift at which every
    patch slips along its slip; decoupled a few patches stick. Both carry the force to 1e-12."""
    result = solve(build(rigid_sphere(64, 0.0, 0.99, coupling)), comm=SELF)
    block = result.summary.tangential
    assert block.force[0] == pytest.approx(39.6, rel=1e-12)
    assert (block.stick_patches == 0) == (coupling == "goodman")


def test_a_contact_that_outgrows_the_box_is_solved_on_the_whole_blanket(monkeypatch):
    """Fully coupled, the tangential problem is solved on the box around the frictionless
    contact; when a pass's contact reaches the box's sides the history is solved again on the
    whole blanket (forced here): the same state to 1e-10, on another part of the blanket."""
    from contactpetsc.solver.tangential import TangentialProblem

    scene = build(rigid_sphere(64, 0.1, 0.6, "full", size=0.8))
    boxed = solve(scene, comm=SELF)
    assert boxed.summary.tangential.part is not None
    holds = TangentialProblem.holds
    monkeypatch.setattr(
        TangentialProblem, "holds", lambda self, p: self.part is None and holds(self, p)
    )
    whole = solve(scene, comm=SELF)
    assert whole.summary.tangential.part is None
    for name in ("pressure", "traction_x", "traction_y"):
        scale = np.abs(boxed.fields[name]).max()
        assert np.abs(whole.fields[name] - boxed.fields[name]).max() < 1e-10 * scale, name


def test_fully_coupled_dense_equals_fft():
    """The fully coupled shift of a rigid sphere on a nu = 0.1 half-space solved with dense
    matrices (normal, tangential and coupling operators: direct sums of the coefficients) and
    with FFT products: the same pressure, traction and shift to 1e-10."""
    answers = {}
    for kind in ("dense", "fft"):
        data = rigid_sphere(32, 0.1, 0.6, "full", size=0.45)
        data["solver"] = {"operator": kind, "rtol": 1e-12}
        answers[kind] = solve(build(data), comm=SELF)
    dense, fft = answers["dense"], answers["fft"]
    assert dense.summary.tangential.operator == "dense"
    assert fft.summary.tangential.operator == "fft"
    for name in ("pressure", "traction_x", "traction_y"):
        scale = np.abs(fft.fields[name]).max()
        assert np.abs(dense.fields[name] - fft.fields[name]).max() < 1e-10 * scale, name
    assert_allclose(dense.summary.tangential.shift[0], fft.summary.tangential.shift[0], rtol=1e-10)
