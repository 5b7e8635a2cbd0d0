"""Issue 29, item 5: stick and slip (``friction.regime = "shift"``) on a periodic blanket.

References and their routes:

* the exact periodic spectra of the three tangential blocks (the Gaussian-integral factorisation
  of ``influence/periodic.py``, orders 0-2 of its axis sums) against brute-force sums over the
  aliases of Cerruti's transformed kernels (a different series, truncated far out and
  extrapolated);
* the periodic tangential operator's Fourier product (the 2 x 2 symbol combined on the unpadded
  spectrum) against the dense block circulant assembled from those brute-force spectra' inverse
  DFTs (numpy, no transposes), its preconditioner against the pseudo-inverse;
* Ciavarella and Jaeger's superposition at ``nu = 0``, where the tangential kernel is the normal
  one: the traction of the stick-slip CG on the periodic tangential operator against ``mu [p(P) -
  p(P - Q/mu)]`` from two frictionless solves (the constrained CG on the normal periodic
  operator), and its load history (Mindlin and Deresiewicz's superposition of such solves), on a
  generated rough surface with many contact spots;
* a bump in a periodic cell (``nu = 0.3``: the ``xy`` block in play) against the same bump on a
  finite blanket (the padded FFT operators, the contact's trimmed box) as the cell grows.
"""

import functools
import math

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.builders import periodic_rough
from contactpetsc.grid import Grid
from contactpetsc.influence.kernels import TangentialKernel
from contactpetsc.influence.periodic import (
    exact_tangential_spectrum,
    grid_wavenumbers,
    spectral_tangential_spectrum,
)
from contactpetsc.influence.tangential import TangentialInfluence
from contactpetsc.scene import scene_from_dict
from contactpetsc.solver import solve

SELF = MPI.COMM_SELF
SHEAR, NU = 1.0 / math.pi, 0.3  # the compliance 1 / (pi G) = 1 mm^2/N


def _symbol(component, along_x, along_y, nu):
    """Cerruti's transformed kernel of a block (the combined bodies, ``1 / (pi G) = 1``)."""
    magnitude = np.hypot(along_x, along_y)
    with np.errstate(divide="ignore", invalid="ignore"):
        value = {
            "xx": 1 / magnitude - nu * along_x**2 / magnitude**3,
            "yy": 1 / magnitude - nu * along_y**2 / magnitude**3,
            "xy": -nu * along_x * along_y / magnitude**3,
        }[component]
    value = 2 * np.pi * value
    value[magnitude == 0] = 0.0
    return value


@functools.lru_cache
def _brute_force(nx, ny, hx, hy, component, nu, terms):
    """``sum_G symbol(q + G) S(q + G)`` over ``|k| <= terms`` aliases a side, every wavevector of
    the grid (the full spectrum, FFT order)."""
    qx, qy = grid_wavenumbers(nx, hx), grid_wavenumbers(ny, hy)
    k = np.arange(-terms, terms + 1)
    out = np.zeros((nx, ny))
    for i, a in enumerate(qx):
        for j, b in enumerate(qy):
            along_x, along_y = a + 2 * np.pi * k[:, None] / hx, b + 2 * np.pi * k[None, :] / hy
            shape = np.sinc(along_x * hx / (2 * np.pi)) * np.sinc(along_y * hy / (2 * np.pi))
            out[i, j] = np.sum(_symbol(component, along_x, along_y, nu) * shape)
    return out


def _extrapolated(nx, ny, hx, hy, component, nu):
    """The brute force at 400 and 800 aliases a side, Richardson-extrapolated: its truncation
    falls as the cube of the terms (measured 8.0x a doubling from 200 to 800)."""
    coarse = _brute_force(nx, ny, hx, hy, component, nu, 400)
    fine = _brute_force(nx, ny, hx, hy, component, nu, 800)
    return fine + (fine - coarse) / 7.0


@pytest.mark.parametrize("component", ["xx", "yy", "xy"])
def test_the_exact_tangential_spectra_are_the_sums_over_the_aliases(component):
    """On a 6 x 5 grid of unequal sides (odd and even counts: the ``xy`` block vanishes on a
    Nyquist wavenumber and where a wavenumber is 0)."""
    nx, ny, hx, hy = 6, 5, 0.5, 0.4
    qx, qy = grid_wavenumbers(nx, hx), grid_wavenumbers(ny, hy)
    ours = exact_tangential_spectrum(qx, qy, hx, hy, TangentialKernel(SHEAR, NU, component))
    reference = _extrapolated(nx, ny, hx, hy, component, NU)
    error = np.abs(ours - reference).max() / np.abs(reference).max()
    assert error < 1e-10, error
    assert ours[0, 0] == 0.0
    if component == "xy":
        assert np.all(ours[0] == 0.0) and np.all(ours[:, 0] == 0.0) and np.all(ours[nx // 2] == 0)
    # the exact kernel is the spectral one at long wavelengths: 1 - O((q h)^2)
    spectral = spectral_tangential_spectrum(qx, qy, hx, hy, TangentialKernel(SHEAR, NU, component))
    if component != "xy":
        assert abs(ours[1, 0] / spectral[1, 0] - 1) < (qx[1] * hx) ** 2 / 5


def _block_circulant(nx, ny, hx, hy, nu):
    """The dense ``[[A_xx, A_xy], [A_xy, A_yy]]`` of the periodic blanket from the brute-force
    spectra: ``T((i - k) mod nx, (j - l) mod ny)`` for each block."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    di = (i.ravel()[:, None] - i.ravel()[None, :]) % nx
    dj = (j.ravel()[:, None] - j.ravel()[None, :]) % ny

    def block(component):
        if nu == 0.0 and component == "xy":
            return np.zeros((nx * ny, nx * ny))
        if nu == 0.0:  # xx = yy, the normal kernel's
            component = "xx"
        table = np.real(np.fft.ifft2(_extrapolated(nx, ny, hx, hy, component, nu)))
        return table[di, dj]

    return np.block([[block("xx"), block("xy")], [block("xy"), block("yy")]])


@pytest.mark.parametrize("nu", [0.0, NU])
def test_the_periodic_tangential_operator_is_the_dense_block_circulant(nu):
    """The product (both components combined in Fourier space at ``nu != 0``, block by block at
    ``nu = 0``), the diagonal, the row-norm bound, symmetry, and the preconditioner: the
    pseudo-inverse (exact but for each component's mean, a rigid shift)."""
    nx, ny, size_x, size_y = 6, 5, 3.0, 2.0  # the spectra test's grid (its sums cached)
    grid = Grid(nx, ny, size_x, size_y, periodic="exact")
    operator = TangentialInfluence("fft", grid, SELF, SHEAR, nu)
    matrix = _block_circulant(nx, ny, size_x / nx, size_y / ny, nu)
    traction = np.random.default_rng(3).normal(size=(2, nx * ny))
    expected = (matrix @ traction.ravel()).reshape(2, -1)
    applied = operator.apply(traction)
    scale = np.abs(expected).max()
    assert np.abs(applied - expected).max() < 1e-10 * scale
    assert np.abs(matrix - matrix.T).max() < 1e-12 * np.abs(matrix).max()
    assert operator.diagonal == pytest.approx((matrix[0, 0], matrix[-1, -1]), rel=1e-10)
    largest_row = np.sqrt(np.max(np.sum(matrix**2, axis=1)))
    assert operator.row_norm_bound == pytest.approx(largest_row, rel=1e-9)
    recovered = operator.precondition(applied)
    mean_free = traction - traction.mean(axis=1, keepdims=True)
    assert np.abs(recovered - mean_free).max() < 1e-10 * np.abs(traction).max()


def _rough(n, force, nu, kernel="exact", regime=None, tangential=None, mu=0.5, **extra):
    """A generated periodic surface (rigid on an elastic blanket of ``nu``) at ``force``."""
    data = periodic_rough(n, force, seed=4)
    data["materials"]["body2"]["poisson_ratio"] = nu
    data["influence"] = {"kernel": kernel}
    data["solver"] = {"rtol": 1e-12}
    if regime is not None:
        data["friction"] = {"coefficient": mu, "regime": regime, "coupling": "decoupled"}
    if tangential is not None:
        data["tangential"] = {"force": [tangential, 0.0]}
    data.update(extra)
    if "history" in extra:  # its states carry the loads
        del data["load"]
    return scene_from_dict(data)


@pytest.mark.parametrize("kernel", ["exact", "spectral"])
def test_ciavarella_jaeger_on_a_periodic_rough_surface(kernel):
    """``nu = 0`` (the tangential blocks are the normal kernel, no ``xy`` block), decoupled, a
    generated surface at 2 % contact (16 spots) and Q = 0.5 mu P: the traction is
    ``mu [p(P) - p(P - Q/mu)]`` to 1e-8 (measured 3.5e-12 exact, 3.1e-12 spectral) and its stick
    zone the contact at ``P - Q/mu``."""
    n, force, mu = 128, 200.0, 0.5
    shear = 0.5 * mu * force
    result = solve(_rough(n, force, 0.0, kernel, "shift", shear, mu), comm=SELF)
    full = solve(_rough(n, force, 0.0, kernel), comm=SELF).pressure
    smaller = solve(_rough(n, force - shear / mu, 0.0, kernel), comm=SELF).pressure
    assert result.summary.rough.clusters > 10
    expected = mu * (full - smaller)
    traction = result.fields["traction_x"].reshape(expected.shape)
    assert np.abs(traction - expected).max() < 1e-8 * np.abs(expected).max()
    assert np.all(result.fields["traction_y"] == 0.0)
    stick = result.fields["stick"].reshape(expected.shape) == 1
    assert np.array_equal(stick & (full > 0), smaller > 0)
    summary = result.summary.tangential
    assert summary.force[0] == pytest.approx(shear, rel=1e-12)
    assert summary.part is None and summary.part_patches == n * n  # the whole period
    assert summary.displacement_check.route == "periodic-sampled"
    assert summary.displacement_check.passed


def test_mindlin_deresiewicz_on_a_periodic_rough_surface():
    """A history at ``nu = 0`` on the generated surface: loading to Q* = 0.7 mu P, unloading to
    ``Q`` (each state from the previous one's traction and slip) and reloading: each state's
    traction the superposition of frictionless pressures, ``q* - 2 q_load((Q* - Q)/2)`` unloading
    and ``-q* + 2 q_load((Q + Q*)/2)`` reloading with ``q_load(Q) = mu [p(P) - p(P - Q/mu)]``, to
    1e-8 (measured 1.2e-11); the loop's energy dissipated."""
    n, force, mu = 128, 200.0, 0.5
    peak = 0.7 * mu * force
    pressures = {}

    def loaded(shear):
        for value in (force, force - shear / mu):
            if value not in pressures:
                pressures[value] = solve(_rough(n, value, 0.0), comm=SELF).pressure
        return mu * (pressures[force] - pressures[force - shear / mu])

    cases = (
        ([peak, 0.2 * peak], loaded(peak) - 2 * loaded(0.4 * peak)),
        ([peak, -peak, 0.4 * peak], -loaded(peak) + 2 * loaded(0.7 * peak)),
    )
    for forces, expected in cases:
        history = [{"normal_force": force, "tangential_force": [q, 0.0]} for q in forces]
        scene = _rough(n, force, 0.0, regime="shift", mu=mu, history=history)
        result = solve(scene, comm=SELF)
        traction = result.fields["traction_x"].reshape(expected.shape)
        assert np.abs(traction - expected).max() < 1e-8 * np.abs(expected).max(), forces
        steps = result.summary.history
        assert [step.tangential.force[0] for step in steps] == pytest.approx(forces, rel=1e-12)
        assert all(step.dissipated_energy > 0 for step in steps)


def _bump(n, size, periodic, shear):
    """A paraboloid (R 10 mm) pressed by 50 N on steel (identical bodies, ``nu = 0.3``) under a
    tangential force, centred in a blanket of ``size``; the traction and the shift."""
    x = (np.arange(n) + 0.5) * size / n - size / 2
    steel = {"young_modulus": 2.1e5, "poisson_ratio": 0.3}
    data = {
        "geometry": {
            "type": "height_map",
            "heights": ((x[:, None] ** 2 + x[None, :] ** 2) / 20.0).tolist(),
        },
        "materials": {"body1": dict(steel), "body2": dict(steel)},
        "load": {"normal_force": 50.0},
        "blanket": {"size_x": size, "size_y": size, "patches_x": n, "patches_y": n},
        "friction": {"coefficient": 0.4, "regime": "shift"},
        "tangential": {"force": [shear, 0.0]},
        "solver": {"rtol": 1e-12},
    }
    if periodic:
        data["blanket"]["periodic"] = True
    result = solve(scene_from_dict(data), comm=SELF)
    traction = np.array([result.fields[f"traction_{axis}"] for axis in "xy"]).reshape(2, n, n)
    return traction, result.summary.tangential


def test_a_shifted_bump_in_a_periodic_cell_tends_to_the_isolated_one():
    """Q = 0.6 mu P on a bump (a 0.2 mm contact radius, 12.8 patches) in a periodic cell of side
    L, the cell grown at a fixed patch size: the traction tends to the finite blanket's (the
    padded FFT blocks on the contact's trimmed box) as the images' field fades (measured 2.1e-3,
    2.6e-4 of the largest traction at L = 2, 4 mm: L^-3), with the same stick zone (156 patches
    each).  The periodic shift is measured from the period's mean surface displacement, which the
    traction's far field moves by O(Q / (G L)): its difference from the isolated shift halves
    with each doubling (measured 7.8e-5, 3.9e-5 mm)."""
    errors, sticks, shifts = [], [], []
    for n, size in ((128, 2.0), (256, 4.0)):
        periodic, ours = _bump(n, size, True, 0.6 * 0.4 * 50.0)
        isolated, theirs = _bump(n, size, False, 0.6 * 0.4 * 50.0)
        errors.append(np.abs(periodic - isolated).max() / np.abs(isolated).max())
        sticks.append(ours.stick_patches - theirs.stick_patches)
        shifts.append(theirs.shift[0] - ours.shift[0])
        assert ours.displacement_check.route == "periodic-sampled"
        assert ours.displacement_check.passed
    assert errors[0] > 6 * errors[1] and errors[1] < 5e-4, errors
    assert max(abs(difference) for difference in sticks) <= 2, sticks
    assert shifts[0] / shifts[1] == pytest.approx(2.0, rel=0.05), shifts
