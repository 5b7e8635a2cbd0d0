"""Grid-convergence studies: observed order, Richardson extrapolation, GCI (no PETSc).

The procedure of Celik et al., "Procedure for estimation and reporting of
uncertainty due to discretization in CFD applications", J. Fluids Eng. 130
(2008) 078001, after Roache: for three grids with patch sizes ``h1 < h2 < h3``
(fine, medium, coarse) and values ``f1, f2, f3``, ``e21 = f2 - f1``,
``e32 = f3 - f2``, ``r21 = h2/h1``, ``r32 = h3/h2``, the observed order ``p``
solves

    p = |ln|e32/e21| + q(p)| / ln r21,    q(p) = ln((r21^p - s)/(r32^p - s)),  s = sign(e32/e21)

(``q = 0`` for a constant ratio); the extrapolated value is
``(r21^p f1 - f2)/(r21^p - 1)`` and the fine grid's error band
``GCI = Fs |(f1 - f2)/f1| / (r21^p - 1)`` with Roache's safety factor ``Fs``
(1.25 when ``p`` is within 10 % of the method's formal order, else 3).
Where the differences oscillate in sign (``s < 0``), grow towards the fine
grid, or vanish, the triplet is not in the asymptotic range: it is reported
so and not extrapolated.

With four levels or more a least-squares fit over all of them is reported
beside the triplet (:func:`least_squares`): contact series, whose edge
crosses patches as the grid is refined, are often not monotone.
"""

import math

import numpy as np

FORMAL_ORDER = 2.0
SAFETY_NEAR = 1.25
SAFETY_FAR = 3.0


def triplet(coarse, medium, fine, h_coarse, h_medium, h_fine, formal_order=FORMAL_ORDER):
    """The observed order, extrapolated value and GCI of one triplet (a dict; ``None`` where
    undefined)."""
    e21, e32 = medium - fine, coarse - medium
    r21, r32 = h_medium / h_fine, h_coarse / h_medium
    scale = max(abs(fine), abs(medium), abs(coarse), 1e-300)
    entry = {"observed_order": None, "extrapolated": None, "gci_fine": None, "asymptotic": False}
    still_fine, still_coarse = abs(e21) <= 1e-14 * scale, abs(e32) <= 1e-14 * scale
    if still_fine and still_coarse:
        entry["reason"] = "the values do not change between levels (to round-off): no order"
        return entry
    if still_fine or still_coarse:
        between = "the two finer" if still_fine else "the two coarser"
        entry["reason"] = (
            f"the values are equal on {between} levels and differ on the other pair (a quantity "
            "that moves in steps, such as patches in contact): no order"
        )
        return entry
    ratio = e32 / e21
    if ratio < 0:
        entry["reason"] = "the differences oscillate in sign: not in the asymptotic range"
        return entry
    if ratio <= 1.0:
        entry["reason"] = "the differences grow towards the fine grid: not in the asymptotic range"
        return entry
    order = math.log(ratio) / math.log(r21)
    for _ in range(100):  # fixed point for unequal ratios (converges at once for equal ones)
        q = math.log((r21**order - 1.0) / (r32**order - 1.0))
        updated = abs(math.log(ratio) + q) / math.log(r21)
        if abs(updated - order) < 1e-12 * max(1.0, order):
            order = updated
            break
        order = updated
    growth = r21**order
    extrapolated = (growth * fine - medium) / (growth - 1.0)
    safety = SAFETY_NEAR if abs(order - formal_order) <= 0.1 * formal_order else SAFETY_FAR
    gci = safety * abs((fine - medium) / fine) / (growth - 1.0) if fine != 0 else None
    entry.update(
        observed_order=order,
        extrapolated=extrapolated,
        gci_fine=gci,
        safety_factor=safety,
        asymptotic=True,
        reason="monotone convergence",
    )
    return entry


# the orders a free least-squares fit may take, and the band around the formal order where its
# estimate is trusted (Eca & Hoekstra: 0.5 <= p < formal + 0.1)
ORDER_RANGE = (0.05, 8.0)
TRUSTED_LOWEST = 0.5


def _fit(h, values, powers):
    """Least squares of ``values = phi0 + sum_k a_k h^powers[k]``:
    ``(phi0, coefficients, fitted, squares)``."""
    design = np.column_stack([np.ones_like(h)] + [h**power for power in powers])
    coefficients, *_ = np.linalg.lstsq(design, values, rcond=None)
    fitted = design @ coefficients
    return coefficients[0], coefficients[1:], fitted, float(np.sum((values - fitted) ** 2))


def _free_order_fit(h, values):
    """The order ``p`` of ``phi0 + a h^p`` that fits best (a scan in log p, then a golden-section
    refinement)."""
    low, high = ORDER_RANGE
    orders = np.exp(np.linspace(math.log(low), math.log(high), 241))
    squares = [_fit(h, values, [p])[3] for p in orders]
    k = int(np.argmin(squares))
    a, b = orders[max(k - 1, 0)], orders[min(k + 1, len(orders) - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(60):
        c, d = b - ratio * (b - a), a + ratio * (b - a)
        if _fit(h, values, [c])[3] <= _fit(h, values, [d])[3]:
            b = d
        else:
            a = c
    return 0.5 * (a + b)


def least_squares(values, patch_sizes, formal_order=FORMAL_ORDER):
    """The discretisation uncertainty of the finest value from a least-squares fit over all levels
    (a dict).

    After Eca & Hoekstra, "A procedure for the estimation of the numerical
    uncertainty of CFD calculations based on grid refinement studies", J.
    Comput. Phys. 262 (2014) 104-130, without their weighted fits: the error
    model ``phi0 + a h^p`` with ``p`` free; when ``p`` is outside ``[0.5,
    formal + 0.1)``, the fixed-order models ``phi0 + a h^formal`` and (below
    0.5) ``phi0 + a h``, ``phi0 + a1 h + a2 h^2``, the one with the smallest
    standard deviation ``sigma``.  The error estimate of the finest value is
    ``eps = |phi_1 - phi0|``; with the data range ``D``, the uncertainty is
    ``U = Fs eps + sigma + |phi_1 - fit(h_1)|`` when ``sigma < D`` (``Fs``
    1.25 for a trusted order, else 3) and ``3 sigma / D (eps + sigma + |phi_1
    - fit(h_1)|)`` otherwise.  Needs four levels.
    """
    values, h = np.asarray(values, dtype=float), np.asarray(patch_sizes, dtype=float)
    if len(values) < 4:
        return None
    h = h / h.min()  # the finest level's patch is 1: the coefficients are on the data's scale
    finest = int(np.argmin(h))
    order = _free_order_fit(h, values)
    models, safety, reason = _candidate_models(order, formal_order, len(values))
    fits = {}
    for name, (powers, freedom) in models.items():
        phi0, _, fitted, squares = _fit(h, values, powers)
        fits[name] = (math.sqrt(squares / max(freedom, 1)), phi0, fitted)
    name = min(fits, key=lambda key: fits[key][0])
    sigma, phi0, fitted = fits[name]
    error = abs(values[finest] - phi0)
    misfit = abs(values[finest] - fitted[finest])
    spread = float(values.max() - values.min())
    if sigma < spread or spread == 0.0:
        uncertainty = safety * error + sigma + misfit
    else:
        uncertainty = 3.0 * sigma / spread * (error + sigma + misfit)
    return {
        "method": "least squares over all levels (Eca & Hoekstra 2014, unweighted)",
        "model": name,
        "fitted_order": order,
        "extrapolated": float(phi0),
        "standard_deviation": sigma,
        "safety_factor": safety,
        "uncertainty": float(uncertainty),
        "band": [float(values[finest] - uncertainty), float(values[finest] + uncertainty)],
        "reason": reason,
    }


def _candidate_models(order, formal_order, count):
    """The error models to fit ``{name: (powers, degrees of freedom)}`` for a free-order fit of
    order ``order`` over ``count`` levels, the safety factor and the reason."""
    if TRUSTED_LOWEST <= order < formal_order + 0.1:
        models = {f"phi0 + a h^p, p = {order:.3g}": ([order], count - 3)}
        safety, reason = (
            SAFETY_NEAR,
            f"the fitted order {order:.3g} is near or below the formal {formal_order:g}",
        )
    elif order >= formal_order + 0.1:
        models = {f"phi0 + a h^{formal_order:g}": ([formal_order], count - 2)}
        safety, reason = (
            SAFETY_NEAR,
            (
                f"the fitted order {order:.3g} is above the formal {formal_order:g}: the formal "
                "order's fit, which estimates a larger error"
            ),
        )
    else:
        models = {
            "phi0 + a h": ([1.0], count - 2),
            f"phi0 + a h^{formal_order:g}": ([formal_order], count - 2),
            "phi0 + a1 h + a2 h^2": ([1.0, 2.0], count - 3),
        }
        safety, reason = (
            SAFETY_FAR,
            (
                f"the fitted order {order:.3g} is below {TRUSTED_LOWEST}: the fixed-order fit with "
                f"the smallest standard deviation, safety factor {SAFETY_FAR:g}"
            ),
        )
    return models, safety, reason


def study(values, patch_sizes, formal_order=FORMAL_ORDER):
    """Every triplet of a quantity's values (coarse to fine), the finest one's estimate and, from
    four levels, the least-squares fit's uncertainty (a dict)."""
    triplets = []
    for k in range(len(values) - 2):
        entry = triplet(
            values[k],
            values[k + 1],
            values[k + 2],
            patch_sizes[k],
            patch_sizes[k + 1],
            patch_sizes[k + 2],
            formal_order,
        )
        entry["levels"] = [k, k + 1, k + 2]
        triplets.append(entry)
    final = (
        triplets[-1]
        if triplets
        else {
            "observed_order": None,
            "extrapolated": None,
            "gci_fine": None,
            "asymptotic": False,
            "reason": "fewer than three levels",
        }
    )
    fitted = least_squares(values, patch_sizes, formal_order)
    reason = final["reason"]
    if fitted is not None and not final["asymptotic"]:
        reason += (
            "; the least-squares fit over all levels gives the uncertainty: "
            f"+-{fitted['uncertainty']:.3g}"
        )
    return {
        "values": list(values),
        "patch_size": list(patch_sizes),
        "observed_order": final["observed_order"],
        "extrapolated": final["extrapolated"],
        "gci_fine": final["gci_fine"],
        "asymptotic": final["asymptotic"],
        "reason": reason,
        "triplets": triplets,
        "least_squares": fitted,
    }


def quantities(summary):
    """The scalar results of a run's :class:`~contactpetsc.summary.Summary` that a study follows:
    ``name -> value`` (names as in summary.json)."""
    normal = summary.normal
    found = {
        name: float(getattr(normal, name))
        for name in ("max_pressure", "approach", "contact_area", "semi_axis_x", "semi_axis_y")
    }
    boundary = summary.contact_boundary
    if boundary is not None:
        for axis in ("semi_axis_x", "semi_axis_y"):
            if getattr(boundary, axis) is not None:
                found[f"boundary_{axis}"] = float(getattr(boundary, axis))
        if boundary.ellipse is not None:
            for axis in ("semi_axis_x", "semi_axis_y"):
                found[f"boundary_ellipse_{axis}"] = float(getattr(boundary.ellipse, axis))
    intensity = summary.stress_intensity
    if intensity is not None:
        found["stress_intensity_max_lower"] = float(intensity.max_lower)
        found["stress_intensity_max_upper"] = float(intensity.max_upper)
    if summary.critical_slope is not None:
        found["critical_slope"] = float(summary.critical_slope.value)
    friction = summary.friction
    if friction is not None:
        for name in ("pressure_centre_shift", "max_pressure_shift"):
            if getattr(friction, name) is not None:
                for axis, value in zip("xy", getattr(friction, name), strict=True):
                    found[f"friction_{name}_{axis}"] = float(value)
    if summary.subsurface is not None:
        for name, entry in summary.subsurface.maxima.items():
            found[f"subsurface_{name}"] = float(entry.value)
    found.update(_tangential_quantities(summary))
    found.update(_slice_quantities(summary.slices))
    found.update(_rough_quantities(summary))
    return found


def _rough_quantities(summary):
    """A periodic contact's (issue 29): the relative area, the mean pressure over E* h'_rms, the
    mean gap, the clusters; with a hardness cap, the plastic area."""
    found = {}
    rough, plastic = summary.rough, summary.plastic
    if rough is not None:
        for name in ("relative_area", "mean_pressure_over_slope", "mean_gap"):
            if getattr(rough, name) is not None:
                found[f"rough_{name}"] = float(getattr(rough, name))
        found["rough_clusters"] = float(rough.clusters)
        found["rough_largest_cluster"] = float(rough.largest_cluster)
    if plastic is not None:
        found["plastic_area"] = float(plastic.plastic_area)
    return found


def _slice_quantities(slices):
    """A roller's slices (issue 28): the loaded length, the edge stress ratio and the largest
    slice load, the solution's and ISO/TS 16281's model's."""
    if slices is None:
        return {}
    found = {
        "slices_loaded_length": float(slices.loaded_length),
        "slices_max_load": float(max(slices.load)),
        "iso_max_load": float(max(slices.iso.load)),
    }
    for name, value in (
        ("slices_edge_stress_ratio", slices.edge_stress_ratio),
        ("iso_edge_stress_ratio", slices.iso.edge_stress_ratio),
    ):
        if math.isfinite(value):
            found[name] = float(value)
    return found


# a vector's component below this fraction of its largest is a zero of symmetry (round-off):
# not a quantity to follow
SYMMETRIC_ZERO = 1e-9


def _tangential_quantities(summary):
    """A shift's or steady rolling's results: the force, and the shift or creepages where they
    are found (not given), the stick area; rolling's spin moment and frictional power.
    Components that vanish by symmetry are left out."""
    found = {}
    shift, rolling = summary.tangential, summary.rolling
    if shift is not None:
        vectors = {"force": shift.force} if shift.control == "shift" else {"shift": shift.shift}
        found.update(_components("tangential", vectors))
        found["tangential_stick_area"] = float(shift.stick_area)
    if rolling is not None:
        vectors = {"force": rolling.force}
        if rolling.control == "force":
            vectors = {"creepage": rolling.creepage}
        found.update(_components("rolling", vectors))
        for name in ("stick_area", "frictional_power"):
            found[f"rolling_{name}"] = float(getattr(rolling, name))
        normal = summary.normal
        arm = max(normal.semi_axis_x or 0.0, normal.semi_axis_y or 0.0)
        if abs(rolling.spin_moment) > SYMMETRIC_ZERO * math.hypot(*rolling.force) * arm:
            found["rolling_spin_moment"] = float(rolling.spin_moment)
    return found


def _components(block, vectors):
    found = {}
    for name, vector in vectors.items():
        largest = max(abs(value) for value in vector)
        for axis, value in zip("xy", vector, strict=True):
            if abs(value) > SYMMETRIC_ZERO * largest:
                found[f"{block}_{name}_{axis}"] = float(value)
    return found
