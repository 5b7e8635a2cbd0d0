"""Issue 29: the hardness cap ``p <= H`` (an elastic-perfectly plastic interface) as the
constrained CG's box constraint.

Reference and its route: the same problem posed as the quadratic programme it is (the
complementary energy ``p K p / 2 + f p`` over ``0 <= p <= H`` with the load as an equality),
assembled as a dense matrix and solved by scipy's SLSQP; not the CG, not its projections.
"""

import numpy as np
import pytest
from mpi4py import MPI
from scipy.optimize import minimize

from contactpetsc.builders import build, hertz
from contactpetsc.errors import SceneError
from contactpetsc.influence import ContactKernel
from contactpetsc.influence.dense import DenseInfluence
from contactpetsc.materials import elastic_constant_k1
from contactpetsc.solver import solve

SELF = MPI.COMM_SELF


def _hertz(n, hardness=None, **options):
    data = hertz(n, **options)
    if hardness is not None:
        data["materials"]["hardness"] = hardness
    return build(data)


def test_a_cap_above_the_peak_changes_nothing():
    free = solve(_hertz(64, solver={"operator": "fft"}), comm=SELF)
    capped = solve(
        _hertz(64, 1.2 * free.summary.normal.max_pressure, solver={"operator": "fft"}), comm=SELF
    )
    scale = free.pressure.max()
    assert np.abs(capped.pressure - free.pressure).max() < 1e-9 * scale
    assert capped.summary.plastic.plastic_patches == 0


# 0.3: most of the contact at the cap (the cap alone would carry the load after the first steps:
# before the shallowest were released, the set at the cap cycled here)
@pytest.mark.parametrize("fraction", [0.8, 0.55, 0.3])
def test_the_capped_contact_is_the_box_constrained_quadratic_programme(fraction):
    n, size = 14, 14.0  # room for the spread contact
    free = solve(_hertz(n, size=size, solver={"operator": "dense"}), comm=SELF)
    hardness = fraction * free.summary.normal.max_pressure
    scene = _hertz(n, hardness, size=size, solver={"operator": "dense", "rtol": 1e-13})
    capped = solve(scene, comm=SELF)
    grid = scene.grid
    k1 = elastic_constant_k1(scene.body1, scene.body2)
    matrix = DenseInfluence(grid, SELF, ContactKernel(k1)).local_rows()
    gap = scene.geometry.gap(grid.x[:, None], grid.y[None, :]).ravel()
    area = grid.patch_area
    # at a given approach delta the box-constrained minimum of p K p / 2 + (f - delta) p (L-BFGS-B,
    # the unknowns p / H in [0, 1]); its load grows with delta: bisection to the normal force
    norm = hardness * matrix[0, 0]

    def capped_at(delta):
        def energy(q):
            product = matrix @ q
            return (0.5 * hardness * q @ product + (gap - delta) @ q) / norm * hardness, (
                hardness * product + gap - delta
            ) / norm * hardness

        start = np.full(grid.size, 0.5)
        found = minimize(
            energy,
            start,
            jac=True,
            method="L-BFGS-B",
            bounds=[(0.0, 1.0)] * grid.size,
            options={"ftol": 1e-16, "gtol": 1e-13, "maxiter": 20000, "maxcor": 50},
        )
        return found.x * hardness

    low, high = 0.0, float(gap.max())
    for _ in range(60):
        delta = 0.5 * (low + high)
        if capped_at(delta).sum() * area < scene.normal_force:
            low = delta
        else:
            high = delta
    reference = capped_at(0.5 * (low + high)).reshape(grid.shape)
    error = np.abs(capped.pressure - reference).max() / hardness
    assert error < 1e-7, error  # measured 1.1e-8 (0.8), 5.9e-12 (0.55), 4.7e-15 (0.3)
    plastic = capped.summary.plastic
    assert plastic.plastic_patches > 0 and capped.pressure.max() == hardness
    assert plastic.plastic_load == pytest.approx(hardness * plastic.plastic_area, rel=1e-13)
    assert capped.summary.normal.total_load == pytest.approx(scene.normal_force, rel=1e-10)
    # the plastic patches overlap (gap <= 0), the elastic ones close, none opens at the cap
    at_cap = capped.pressure >= hardness
    assert (
        np.max(capped.fields["gap"][at_cap]) <= 1e-10 * np.abs(capped.fields["displacement"]).max()
    )


def test_a_small_load_on_a_rough_surface_mostly_at_the_cap_converges_to_a_solution():
    """A few N on a generated periodic surface with a cap far below the elastic peaks: nearly every
    loaded patch is at the cap (the constrained CG's free set a handful of patches; before the
    load's water filling it broke down here).  The answer meets the conditions that define the
    capped contact, read from its fields (no solver route): 0 <= p <= H, the load carried, the gap
    >= 0 where p = 0, closed where 0 < p < H, <= 0 at the cap."""
    from contactpetsc.builders import periodic_rough
    from contactpetsc.scene import scene_from_dict

    hardness = 5000.0
    data = periodic_rough(256, 10.0, hardness=hardness, short_cutoff=1.0 / 64)
    data["solver"] = {"rtol": 1e-10}
    result = solve(scene_from_dict(data), comm=SELF)
    at_cap, free = _the_capped_contact_conditions(result, hardness)
    assert np.count_nonzero(at_cap) > 5 * np.count_nonzero(free) > 0


def _the_capped_contact_conditions(result, hardness):
    """Assert what defines the capped contact, from the result's fields alone: ``0 <= p <= H``,
    the load carried, the gap closed where ``0 < p < H``, open (>= 0) where ``p = 0``, closed or
    overlapping (<= 0) at the cap; the ``plastic`` block counts the patches at the cap.  Returns
    the masks of the patches at the cap and of the free ones."""
    pressure, gap = result.pressure, result.fields["gap"]
    at_cap, free = pressure >= hardness, (pressure > 0) & (pressure < hardness)
    assert result.summary.plastic.plastic_patches == np.count_nonzero(at_cap)
    assert 0.0 <= pressure.min() and pressure.max() == hardness
    assert result.summary.normal.total_load == pytest.approx(result.scene.normal_force, rel=1e-10)
    scale = np.abs(result.fields["displacement"]).max()
    assert np.abs(gap[free]).max() <= 1e-8 * scale
    assert gap[pressure == 0].min() >= -1e-8 * scale
    assert gap[at_cap].max() <= 1e-8 * scale
    return at_cap, free


@pytest.mark.parametrize("fraction, n", [(0.2, 48), (0.15, 96)])
def test_a_cap_far_below_the_elastic_peak_converges_to_a_solution(fraction, n):
    """Hertz's contact under a cap of 0.2 and 0.15 p0: the plastic core carries most of the load.
    The CG's first steps cap more patches than the load needs; keeping at the cap those that
    overlap deepest (not scaling every pressure below it, which emptied the set at the cap and
    made it cycle: 2000 iterations without converging) converges in 17-18 iterations.  Checked by
    the conditions that define the answer."""
    free = solve(_hertz(n, size=24.0, solver={"operator": "fft"}), comm=SELF)
    hardness = fraction * free.summary.normal.max_pressure
    capped = solve(
        _hertz(n, hardness, size=24.0, solver={"operator": "fft", "rtol": 1e-12}), comm=SELF
    )
    at_cap, free_patches = _the_capped_contact_conditions(capped, hardness)
    assert np.count_nonzero(at_cap) > 2 * np.count_nonzero(free_patches)
    assert capped.summary.solve.iterations < 60


def test_a_lower_cap_spreads_the_contact():
    areas, plastic = [], []
    for hardness in (3000.0, 2500.0, 2000.0):
        result = solve(_hertz(48, hardness, size=14.0, solver={"operator": "fft"}), comm=SELF)
        areas.append(result.summary.normal.contact_area)
        plastic.append(result.summary.plastic.plastic_area)
    assert areas == sorted(areas) and plastic == sorted(plastic), (areas, plastic)


@pytest.mark.parametrize(
    "change, key",
    [
        (lambda d: d["materials"].update(hardness=0.0), "materials.hardness"),
        (lambda d: d["materials"].update(hardness=-5.0), "materials.hardness"),
        (
            lambda d: (
                d["materials"].update(hardness=2000.0),
                d["solver"].update(method="active-set"),
            ),
            "materials.hardness",
        ),
        (
            lambda d: (
                d["materials"].update(hardness=2000.0),
                d.update(
                    friction={"coefficient": 0.3, "regime": "shift"},
                    tangential={"force": [10.0, 0.0]},
                ),
            ),
            "materials.hardness",
        ),
        (
            lambda d: (
                d["materials"].update(hardness=2000.0),
                d["blanket"].update(spacing_y="cosine"),
            ),
            "materials.hardness",
        ),
        (
            # 100 MPa on the 10.16 x 10.16 mm blanket carries at most 10.3 kN, not 88.96 kN
            lambda d: d["materials"].update(hardness=100.0),
            "materials.hardness",
        ),
    ],
    ids=["zero", "negative", "active set", "shift", "graded", "below the mean pressure"],
)
def test_bad_hardness_is_named(change, key):
    data = hertz(16, solver={"operator": "dense"})
    change(data)
    with pytest.raises(SceneError) as error:
        build(data)
    assert error.value.key == key, str(error.value)
