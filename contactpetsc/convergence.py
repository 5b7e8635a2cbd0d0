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
"""
import math

FORMAL_ORDER = 2.0
SAFETY_NEAR = 1.25
SAFETY_FAR = 3.0


def triplet(coarse, medium, fine, h_coarse, h_medium, h_fine, formal_order=FORMAL_ORDER):
    """The observed order, extrapolated value and GCI of one triplet (a dict; ``None`` where undefined)."""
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
        entry["reason"] = (f"the values are equal on {between} levels and differ on the other pair (a quantity "
                           f"that moves in steps, such as patches in contact): no order")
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
        q = math.log((r21 ** order - 1.0) / (r32 ** order - 1.0))
        updated = abs(math.log(ratio) + q) / math.log(r21)
        if abs(updated - order) < 1e-12 * max(1.0, order):
            order = updated
            break
        order = updated
    growth = r21 ** order
    extrapolated = (growth * fine - medium) / (growth - 1.0)
    safety = SAFETY_NEAR if abs(order - formal_order) <= 0.1 * formal_order else SAFETY_FAR
    gci = safety * abs((fine - medium) / fine) / (growth - 1.0) if fine != 0 else None
    entry.update(observed_order=order, extrapolated=extrapolated, gci_fine=gci, safety_factor=safety,
                 asymptotic=True, reason="monotone convergence")
    return entry


def study(values, patch_sizes, formal_order=FORMAL_ORDER):
    """Every triplet of a quantity's values (coarse to fine) and the finest one's estimate (a dict)."""
    triplets = []
    for k in range(len(values) - 2):
        entry = triplet(values[k], values[k + 1], values[k + 2], patch_sizes[k], patch_sizes[k + 1],
                        patch_sizes[k + 2], formal_order)
        entry["levels"] = [k, k + 1, k + 2]
        triplets.append(entry)
    final = triplets[-1] if triplets else {"observed_order": None, "extrapolated": None, "gci_fine": None,
                                           "asymptotic": False, "reason": "fewer than three levels"}
    return {"values": list(values), "patch_size": list(patch_sizes), "observed_order": final["observed_order"],
            "extrapolated": final["extrapolated"], "gci_fine": final["gci_fine"], "asymptotic": final["asymptotic"],
            "reason": final["reason"], "triplets": triplets}


def quantities(summary):
    """The scalar results of a run's :class:`~contactpetsc.summary.Summary` that a study follows:
    ``name -> value`` (names as in summary.json)."""
    normal = summary.normal
    found = {name: float(getattr(normal, name))
             for name in ("max_pressure", "approach", "contact_area", "semi_axis_x", "semi_axis_y")}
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
                for axis, value in zip("xy", getattr(friction, name)):
                    found[f"friction_{name}_{axis}"] = float(value)
    if summary.subsurface is not None:
        for name, entry in summary.subsurface.maxima.items():
            found[f"subsurface_{name}"] = float(entry.value)
    return found
