"""Plausibility of a scene's numbers: one warning line for a value outside any physical range, never
an error.

The usual mistake is a unit: a modulus in Pa (2.1e11 "MPa"), radii in
metres, a load in kN.  Each check names the field and the range it expects
(README, "Units"); the resolution check (``solver/checks.py``) catches the
consequence, a contact of a few patches, and these name the likely cause.
"""

import math

# MPa: diamond's Young's modulus is about 1.05e6 MPa; the softest gels about 1e-3 MPa
MODULUS_RANGE = (1e-4, 1.2e6)
# MPa: no solid carries a contact pressure above 100 GPa
LARGEST_PRESSURE = 1e5
# mm: radii of curvature from a micrometre to a kilometre
RADIUS_RANGE = (1e-3, 1e6)


def input_warnings(scene):
    """Warnings about the scene's moduli and radii (strings, one a field). Not collective."""
    found = []
    low, high = MODULUS_RANGE
    for name, body in (("body1", scene.body1), ("body2", scene.body2)):
        modulus = body.young_modulus
        if math.isinf(modulus):
            continue
        if modulus > high:
            found.append(
                f"materials.{name}.young_modulus = {modulus:g} MPa is above any solid's ({high:g} "
                "MPa, diamond): was it given in Pa? (units are mm, N, MPa)"
            )
        elif modulus < low:
            found.append(
                f"materials.{name}.young_modulus = {modulus:g} MPa is below any solid's ({low:g} "
                "MPa): was it given in GPa? (units are mm, N, MPa)"
            )
    low, high = RADIUS_RANGE
    geometry = scene.geometry
    for field in ("radius", "crown_radius", "radius_x", "radius_y"):
        value = getattr(geometry, field, None)
        # a concave one < 0
        if value is not None and math.isfinite(value) and not low <= abs(value) <= high:
            found.append(
                f"geometry.{field} = {value:g} mm is outside {low:g} .. {high:g} mm: was it given "
                "in m? (units are mm, N, MPa)"
            )
    return found


def result_warnings(summary):
    """Warnings about a solved summary's numbers (a pressure above any solid's strength; a
    tangential force carried with no patch sticking). Not collective."""
    warnings = []
    pressure = summary.normal.max_pressure
    if pressure > LARGEST_PRESSURE:
        warnings.append(
            f"the largest pressure, {pressure:g} MPa, is above what any solid carries "
            f"({LARGEST_PRESSURE:g} MPa): check the units of the moduli (MPa) and the load (N)"
        )
    blocks = [step.tangential for step in summary.history or []] or [summary.tangential]
    sliding = [
        k + 1
        for k, block in enumerate(blocks)
        if block is not None
        and block.control == "force"
        and block.stick_patches == 0
        and any(block.force)
    ]
    if sliding:
        where = "" if summary.history is None else f" (states {', '.join(map(str, sliding))})"
        warnings.append(
            f"no patch sticks under the tangential force{where}: the stick zone is smaller than "
            "a patch (for a sphere a (1 - Q/(mu P))^(1/3)), and the traction's slip directions "
            "spread to carry the force instead, so the rigid shift there is the grid's, not the "
            "contact's (it grows without bound as Q -> mu P); refine the blanket, or use "
            "regime = 'sliding' for the traction at saturation"
        )
    rolling = summary.rolling
    if (
        rolling is not None
        and rolling.stick_patches == 0
        and any(rolling.creepage + [rolling.spin])
    ):
        warnings.append(
            "no patch sticks in rolling: the creepage saturates the contact (the creep force is "
            f"mu Fn along the slip, |F| = {math.hypot(*rolling.force):.6g} N); a smaller "
            "rolling.creepage gives the rising part of the creep curve"
        )
    return warnings
