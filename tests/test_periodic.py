"""Issue 29: periodic blankets, their two kernels, and Westergaard's wavy surface.

References and their routes: the exact kernel's spectrum (the Gaussian-integral factorisation of
``influence/periodic.py``) against a brute-force sum over the aliases (a different series,
truncated far out); the operator's FFT product against a dense circulant matrix assembled from
that brute-force spectrum's inverse DFT (numpy, no transposes); Westergaard's closed form
(Johnson, Contact Mechanics, 13.2) for the contact width and pressure.
"""

import functools
import math

import numpy as np
import pytest
from mpi4py import MPI

from contactpetsc.builders import periodic_rough
from contactpetsc.errors import SceneError
from contactpetsc.grid import Grid
from contactpetsc.influence import ContactKernel, make_operator
from contactpetsc.influence.periodic import (
    exact_cerruti_spectrum,
    exact_spectrum,
    grid_wavenumbers,
    spectral_spectrum,
)
from contactpetsc.scene import scene_from_dict
from contactpetsc.solver import solve

SELF = MPI.COMM_SELF
K1 = 1.0 / math.pi  # E* = 1 MPa


@functools.lru_cache
def _brute_force_spectrum(nx, ny, hx, hy, terms):
    """``sum_G 2 / (E* |q|) sinc sinc`` over ``|k| <= terms`` aliases a side (E* = 1)."""
    qx = grid_wavenumbers(nx, hx)
    qy = np.abs(grid_wavenumbers(ny, hy))
    k = np.arange(-terms, terms + 1)
    out = np.zeros((nx, ny))
    for i, a in enumerate(qx):
        for j, b in enumerate(qy):
            along_x, along_y = a + 2 * np.pi * k[:, None] / hx, b + 2 * np.pi * k[None, :] / hy
            magnitude = np.hypot(along_x, along_y)
            with np.errstate(divide="ignore", invalid="ignore"):
                term = (
                    2.0
                    / magnitude
                    * np.sinc(along_x * hx / (2 * np.pi))
                    * np.sinc(along_y * hy / (2 * np.pi))
                )
            term[magnitude == 0] = 0.0
            out[i, j] = term.sum()
    return out


def test_the_exact_spectrum_is_the_sum_over_the_aliases():
    nx, ny, hx, hy = 8, 6, 0.25, 0.25 * 1.3
    qx = grid_wavenumbers(nx, hx)
    qy = np.abs(grid_wavenumbers(ny, hy)[: ny // 2 + 1])
    ours = exact_spectrum(qx, qy, hx, hy, K1)
    reference = _brute_force_spectrum(nx, ny, hx, hy, 1500)[:, : ny // 2 + 1]
    # the brute force's truncation (about 1/terms^2 of its alternating tail) bounds the agreement
    assert np.max(np.abs(ours - reference)) < 1e-10 * np.abs(reference).max()
    assert ours[0, 0] == 0.0
    # the exact kernel is the spectral one at long wavelengths: 1 - O((q h)^2)
    spectral = spectral_spectrum(qx, qy, K1)
    assert abs(ours[1, 0] / spectral[1, 0] - 1) < (qx[1] * hx) ** 2 / 10


def test_the_periodic_product_is_the_dense_circulant():
    grid = Grid(8, 6, 2.0, 1.95, periodic="exact")
    operator = make_operator("fft", grid, SELF, ContactKernel(K1))
    table = np.real(np.fft.ifft2(_brute_force_spectrum(8, 6, 0.25, 0.325, 1500)))
    rng = np.random.default_rng(5)
    pressure = rng.uniform(0.0, 1.0, grid.shape)
    # u_ij = sum_kl T((i - k) mod nx, (j - l) mod ny) p_kl, assembled and summed without an FFT
    i, j = np.meshgrid(np.arange(8), np.arange(6), indexing="ij")
    matrix = table[
        (i.ravel()[:, None] - i.ravel()[None, :]) % 8, (j.ravel()[:, None] - j.ravel()[None, :]) % 6
    ]
    expected = (matrix @ pressure.ravel()).reshape(grid.shape)
    applied = operator.apply(pressure)
    assert np.max(np.abs(applied - expected)) < 1e-10 * np.abs(expected).max()
    assert np.allclose(matrix, matrix.T, rtol=0, atol=1e-15 * np.abs(matrix).max())
    np.testing.assert_allclose(
        operator.table_rows(), table, rtol=0, atol=1e-10 * np.abs(table).max()
    )


def westergaard(ratio, n=1024, kernel="exact", wavelength=1.0, amplitude=0.01):
    """Westergaard's wavy surface on a periodic strip one wavelength long (``n`` patches along x,
    4 across), at mean pressure ``ratio p*`` (``p* = pi E* amplitude / wavelength``, E* = 1)."""
    width = 4 * wavelength / n
    mean = ratio * math.pi * amplitude / wavelength
    data = {
        "geometry": {"type": "sinusoid", "amplitude": amplitude, "wavelength_x": wavelength},
        "materials": {
            "body1": {"rigid": True},
            "body2": {"young_modulus": 1.0, "poisson_ratio": 0.0},
        },
        "load": {"normal_force": mean * wavelength * width},
        "blanket": {
            "size_x": wavelength,
            "size_y": width,
            "patches_x": n,
            "patches_y": 4,
            "periodic": True,
        },
        "influence": {"kernel": kernel},
        "solver": {"rtol": 1e-12},
    }
    return solve(scene_from_dict(data), comm=SELF), mean


@pytest.mark.parametrize("ratio", [0.05, 0.3, 0.6, 0.9])
def test_westergaards_partial_contact(ratio):
    result, mean = westergaard(ratio)
    a = math.asin(math.sqrt(ratio)) / math.pi  # half-width over the wavelength (1 mm)
    # the contact width from the boundary points of eqs. (31)-(32)
    width = result.summary.contact_boundary.semi_axis_x
    assert abs(width / a - 1) < 0.005, (width, a)
    x = result.grid.x
    sin_a = math.sin(math.pi * a)
    inside = np.maximum(sin_a**2 - np.sin(math.pi * x) ** 2, 0.0)
    exact = np.where(np.abs(x) < a, 2 * mean / sin_a**2 * np.cos(math.pi * x) * np.sqrt(inside), 0)
    pressure = result.pressure[:, 0]
    assert np.linalg.norm(pressure - exact) / np.linalg.norm(exact) < 0.01
    assert np.all(result.pressure == result.pressure[:, :1])  # uniform across the strip
    assert result.summary.checks.displacement.route == "periodic-sampled"
    # the rough block's spectral rms slope of a grid mode: Delta (2 pi / lambda) / sqrt(2), exact
    rough = result.summary.rough
    slope = 0.01 * 2 * math.pi / math.sqrt(2)
    assert rough.rms_slope == pytest.approx(slope, rel=1e-12)
    assert rough.mean_pressure_over_slope == pytest.approx(mean / slope, rel=1e-12)


def test_westergaards_full_contact():
    """Beyond p*: p = p_mean + p* cos(2 pi x / wavelength).  The spectral kernel is exact for a
    grid mode (to rounding); the exact kernel has the patch discretization's (q h)^2 / 24."""
    for kernel, limit in (("spectral", 1e-10), ("exact", 2e-6)):
        result, mean = westergaard(1.2, kernel=kernel)
        p_star = math.pi * 0.01
        exact = mean + p_star * np.cos(2 * math.pi * result.grid.x)
        error = np.max(np.abs(result.pressure[:, 0] - exact)) / p_star
        assert error < limit, (kernel, error)
    assert error > 1e-7  # the exact kernel is not the spectral one


@pytest.mark.parametrize(
    "change, key",
    [
        (
            lambda d: d.update(geometry={"type": "quadratic", "radius_x": 10.0, "radius_y": 10.0}),
            "blanket.periodic",
        ),
        (lambda d: d["geometry"].update(wavelength_x=0.3), "geometry.wavelength_x"),
        (lambda d: d["blanket"].update(periodic=False), "influence.kernel"),
        (lambda d: d["solver"].update(operator="dense"), "solver.operator"),
        (
            lambda d: d.update(
                friction={"coefficient": 0.2, "regime": "rolling"},
                rolling={"creepage": [1e-4, 0.0]},
            ),
            "friction.regime",
        ),
        (lambda d: d["influence"].update(kernel="gaussian"), "influence.kernel"),
        (lambda d: d["blanket"].update(edge_elements="singular"), "blanket.edge_elements"),
    ],
    ids=["sphere", "wavelength", "kernel alone", "dense", "rolling", "kernel name", "singular"],
)
def test_what_a_periodic_blanket_does_not_take_is_named(change, key):
    data = {
        "geometry": {"type": "sinusoid", "amplitude": 0.01, "wavelength_x": 1.0},
        "materials": {
            "body1": {"rigid": True},
            "body2": {"young_modulus": 1.0, "poisson_ratio": 0.0},
        },
        "load": {"normal_force": 1e-4},
        "blanket": {
            "size_x": 1.0,
            "size_y": 1.0,
            "patches_x": 16,
            "patches_y": 16,
            "periodic": True,
        },
        "influence": {"kernel": "exact"},
        "solver": {},
    }
    change(data)
    with pytest.raises(SceneError) as error:
        scene_from_dict(data)
    assert error.value.key == key, str(error.value)


def test_the_rough_block_of_a_generated_surface():
    """The ``rough`` block against the fields it summarises: the contact's share of the patches,
    the mean gap, the histogram's total (the patches out of contact), the clusters against a flood
    fill with the period's edges wrapped (tests/test_clusters.py)."""
    from tests.test_clusters import flood_fill

    data = periodic_rough(64, 300.0, seed=5)
    result = solve(scene_from_dict(data), comm=SELF)
    rough, contact = result.summary.rough, result.contact
    assert rough.relative_area == np.count_nonzero(contact) / contact.size
    gap = np.where(contact, 0.0, np.maximum(result.fields["gap"], 0.0))
    assert rough.mean_gap == pytest.approx(gap.mean(), rel=1e-12)
    assert sum(rough.gap_counts) == np.count_nonzero(~contact)
    assert (rough.clusters, rough.largest_cluster) == (
        flood_fill(contact, True)[0],
        flood_fill(contact, True)[1][0],
    )
    assert rough.clusters > 3
    # made with rms slope 0.1: the rough block's slope (from the initial gap) is it
    assert rough.rms_slope == pytest.approx(0.1, rel=1e-12)
    assert rough.mean_pressure_over_slope == pytest.approx(10 * rough.mean_pressure_over_modulus)


def test_the_rms_slope_of_a_surface_given_by_its_rms_height():
    """A surface made with ``rms_height`` (and so one read as a height map): the rough block's
    slope (rfft rows, column transforms, the rank's column slab) against numpy's ``fft2`` of the
    whole gap, ``sqrt(sum q^2 |H|^2) / N``; the block's p / (E* h'_rms) with it."""
    from contactpetsc.influence.periodic import grid_wavenumbers

    data = periodic_rough(48, 100.0, seed=11, hurst=0.6, rms_height=2e-3, rolloff_wavelength=0.3)
    data["blanket"].update(size_y=0.5, patches_y=30)
    result = solve(scene_from_dict(data), comm=SELF)
    gap = result.fields["initial_gap"]
    nx, ny = gap.shape
    q2 = grid_wavenumbers(nx, 1.0 / nx)[:, None] ** 2 + grid_wavenumbers(ny, 0.5 / ny)[None, :] ** 2
    slope = math.sqrt(np.sum(q2 * np.abs(np.fft.fft2(gap)) ** 2)) / (nx * ny)
    rough = result.summary.rough
    assert rough.rms_slope == pytest.approx(slope, rel=1e-12)
    modulus = 2.1e5 / (1 - 0.3**2)
    assert rough.mean_pressure_over_slope == pytest.approx(100.0 / 0.5 / (modulus * slope))


# --- sliding friction on a periodic blanket: the Cerruti term's circulant -----------------------


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.0, 1.0), (0.6, 0.8)])
def test_the_exact_cerruti_spectrum_is_the_sum_over_the_aliases(direction):
    """``sum_G 2 pi i (q + G) . d / |q + G|^2 S(q + G)`` summed directly over 200 and 400 aliases a
    side, Richardson-extrapolated (the truncation falls as the square of the terms: measured 16x
    from 200 to 800), against the Gaussian-factorised quadrature on a 6 x 5 grid (odd and even
    counts: the Nyquist wavenumbers' odd part vanishes)."""
    nx, ny, hx, hy = 6, 5, 0.5, 0.4
    qx, qy = grid_wavenumbers(nx, hx), grid_wavenumbers(ny, hy)
    exact = exact_cerruti_spectrum(qx, qy, hx, hy, 1.0, direction)

    def brute(terms):
        k = np.arange(-terms, terms + 1)
        out = np.zeros((nx, ny), complex)
        for i, a in enumerate(qx):
            for j, b in enumerate(qy):
                along_x, along_y = a + 2 * np.pi * k[:, None] / hx, b + 2 * np.pi * k[None, :] / hy
                square = along_x**2 + along_y**2
                with np.errstate(divide="ignore", invalid="ignore"):
                    term = (
                        2j
                        * np.pi
                        * (direction[0] * along_x + direction[1] * along_y)
                        / square
                        * np.sinc(along_x * hx / (2 * np.pi))
                        * np.sinc(along_y * hy / (2 * np.pi))
                    )
                term[square == 0] = 0.0
                out[i, j] = term.sum()
        return out

    coarse, fine = brute(200), brute(400)
    extrapolated = fine + (fine - coarse) / 3.0
    error = np.abs(exact - extrapolated).max() / np.abs(exact).max()
    assert error < 1e-8, error
    assert np.all(exact[nx // 2] == 0.0) if direction[1] == 0.0 else True  # the x Nyquist row


def test_the_periodic_coupled_operator_is_the_finite_one_and_its_images():
    """The exact periodic kernel (Boussinesq + Cerruti, K2 along (0.6, 0.8)) applied to a patch of
    pressure, against the finite blanket's FFT operator (the patch kernel in real space, no
    images): near the load they differ by the images' smooth field; after a quadratic fit the rest
    falls as L^-4 with the period (measured 1.2e-3, 7.7e-5, 4.8e-6 for the Cerruti part alone)."""
    rests = []
    kernel = ContactKernel(1.0, 0.8, (0.6, 0.8))
    for n in (64, 128, 256):
        size = n / 128
        periodic = make_operator("fft", Grid(n, n, size, size, periodic="exact"), SELF, kernel)
        finite = make_operator("fft", Grid(n, n, size, size), SELF, kernel)
        pressure = np.zeros((n, n))
        c = n // 2
        pressure[c - 2 : c + 2, c - 1 : c + 3] = 1.0
        near = (slice(c - 12, c + 12), slice(c - 12, c + 12))
        reference = finite.apply(pressure)[near]
        difference = (periodic.apply(pressure)[near] - reference).ravel()
        x, y = (
            values.ravel() for values in np.meshgrid(np.arange(24), np.arange(24), indexing="ij")
        )
        fit = np.c_[np.ones(x.size), x, y, x * x, y * y, x * y]
        rest = difference - fit @ np.linalg.lstsq(fit, difference, rcond=None)[0]
        rests.append(np.abs(rest).max() / np.abs(reference).max())
    assert rests[0] > 10 * rests[1] > 100 * rests[2], rests
    assert rests[2] < 1e-5, rests


def _bump(n, size, coefficient, periodic):
    """A paraboloid (R 10 mm) pressed by 50 N on steel, centred in a blanket of ``size``."""
    x = (np.arange(n) + 0.5) * size / n - size / 2
    data = {
        "geometry": {
            "type": "height_map",
            "heights": ((x[:, None] ** 2 + x[None, :] ** 2) / 20.0).tolist(),
        },
        "materials": {
            "body1": {"rigid": True},
            "body2": {"young_modulus": 2.1e5, "poisson_ratio": 0.3},
        },
        "load": {"normal_force": 50.0},
        "blanket": {"size_x": size, "size_y": size, "patches_x": n, "patches_y": n},
        "solver": {"rtol": 1e-12},
    }
    if periodic:
        data["blanket"]["periodic"] = True
    if coefficient:
        data["friction"] = {"coefficient": coefficient}
    return solve(scene_from_dict(data), comm=SELF), x


def _centre(result, x):
    return float((result.pressure * x[:, None]).sum() / result.pressure.sum())


def test_sliding_on_a_periodic_blanket_tends_to_the_isolated_contact():
    """Full sliding (mu 0.4, rigid on steel: K2/K1 = -0.114) of a bump in a periodic cell of side
    L, the cell refined with L at a fixed patch size: the pressure tends to the finite blanket's
    (its Cerruti fixed point on the padded FFT) as L^-2 (the images' Cerruti field; measured
    1.96e-3, 4.5e-4 at L = 2, 4 mm), and so does the shift of the pressure centre by friction
    (0.95 %, 0.24 % of it).  The coupled displacement is checked by the periodic route's direct
    circular sums of the coupled table."""
    errors, shifts = [], []
    for n, size in ((64, 2.0), (128, 4.0)):
        sliding, x = _bump(n, size, 0.4, True)
        assert sliding.summary.solve.method == "fixed-point"
        assert sliding.summary.checks.displacement.route == "periodic-sampled"
        assert sliding.summary.checks.displacement.passed
        isolated = _bump(n, size, 0.4, False)[0]
        errors.append(np.abs(sliding.pressure - isolated.pressure).max() / isolated.pressure.max())
        periodic_shift = _centre(sliding, x) - _centre(_bump(n, size, 0.0, True)[0], x)
        isolated_shift = _centre(isolated, x) - _centre(_bump(n, size, 0.0, False)[0], x)
        shifts.append(abs(periodic_shift / isolated_shift - 1))
    assert errors[0] > 3.5 * errors[1] and errors[1] < 1e-3, errors
    assert shifts[0] < 0.015 and shifts[1] < 0.004, shifts
