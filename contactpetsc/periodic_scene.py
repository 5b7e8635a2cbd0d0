"""The scene fields of periodic contact (issue 29): ``blanket.periodic``, ``[influence] kernel``,
``geometry.type = "sinusoid"``, and what a periodic blanket takes, each refusal naming the field.

Called by :mod:`contactpetsc.scene` with its table reader.
"""

import dataclasses
import math

from .errors import SceneError
from .geometry import HeightMapGap, SelfAffineGap, SinusoidGap
from .influence.periodic import KERNELS
from .surfaces import SelfAffine

# a size this close to a whole number of wavelengths is one (relative)
WHOLE = 1e-9


def read_sinusoid(table):
    """``geometry.type = "sinusoid"``: ``amplitude`` (mm), ``wavelength_x``, ``wavelength_y``."""
    sinusoid = SinusoidGap(
        amplitude=table.number("amplitude", required=True, positive=True),
        wavelength_x=table.number("wavelength_x", required=True, positive=True),
        wavelength_y=table.number("wavelength_y", default=math.inf, positive=True, allow_inf=True),
    )
    table.finish()
    return sinusoid


def read_self_affine(table, grid):
    """``geometry.type = "self_affine"`` (:mod:`contactpetsc.surfaces`): ``hurst``, ``rms_height``
    or ``rms_slope``, ``rolloff_wavelength``, ``short_cutoff``, ``long_cutoff``, ``seed``; on a
    periodic blanket, its cutoffs between the grid's Nyquist wavelength and the blanket."""
    hurst = table.number("hurst", required=True)
    if not 0.0 < hurst < 1.0:
        raise SceneError(table.key("hurst"), f"must be between 0 and 1 (exclusive), got {hurst:g}")
    given = [name for name in ("rms_height", "rms_slope") if table.has(name)]
    if len(given) != 1:
        raise SceneError(
            table.key("rms_height"),
            "give one of rms_height (mm) and rms_slope, not both or neither",
        )
    amplitude = table.number(given[0], required=True, positive=True)
    surface = SelfAffine(
        hurst=hurst,
        rolloff_wavelength=table.number("rolloff_wavelength", required=True, positive=True),
        short_cutoff=table.number("short_cutoff", required=True, positive=True),
        long_cutoff=table.number("long_cutoff", default=None, positive=True),
        seed=table.integer("seed", default=0, minimum=0),
        **{given[0]: amplitude},
    )
    table.finish()
    if grid.periodic is None:
        raise SceneError(
            "blanket.periodic",
            "must be true for geometry.type = 'self_affine' (the generated surface is one period); "
            "for a finite blanket write it with `contactpetsc surface` and read it as a height_map",
        )
    nyquist = 2.0 * max(grid.patch_size_x, grid.patch_size_y)
    longest = max(grid.size_x, grid.size_y)
    long_cutoff = surface.long_cutoff or longest
    order = (
        ("short_cutoff", surface.short_cutoff, nyquist, surface.rolloff_wavelength),
        ("rolloff_wavelength", surface.rolloff_wavelength, surface.short_cutoff, long_cutoff),
        ("long_cutoff", long_cutoff, surface.rolloff_wavelength, longest),
    )
    for name, value, low, high in order:
        if not low * (1 - 1e-12) <= value <= high * (1 + 1e-12):
            raise SceneError(
                table.key(name),
                f"must lie between {low:g} and {high:g} mm (short_cutoff >= 2 patches, the grid's "
                "Nyquist wavelength, <= rolloff_wavelength <= long_cutoff <= the blanket), got "
                f"{value:g}",
            )
    return SelfAffineGap(surface)


def read_influence(table, grid):
    """``grid`` made periodic with the kernel of ``[influence]`` when ``blanket.periodic``."""
    kernel = "exact"
    if table is not None:
        kernel = table.string("kernel", default="exact", choices=KERNELS)
        table.finish()
        if grid.periodic is None:
            raise SceneError(
                "influence.kernel", "applies to a periodic blanket (blanket.periodic = true)"
            )
    if grid.periodic is None:
        return grid
    return dataclasses.replace(grid, periodic=kernel)


def check_periodic(scene_parts):
    """What a periodic blanket does not take: a geometry that is not periodic on it, graded
    patches, singular edges, the dense operator, rolling, stresses under the surface (not yet).
    ``scene_parts``: a dict of the scene's pieces."""
    grid = scene_parts["grid"]
    if grid.periodic is None:
        return
    geometry = scene_parts["geometry"]
    if isinstance(geometry, SinusoidGap):
        for axis, wavelength, size in (
            ("x", geometry.wavelength_x, grid.size_x),
            ("y", geometry.wavelength_y, grid.size_y),
        ):
            if math.isinf(wavelength):
                continue
            periods = size / wavelength
            if abs(periods - round(periods)) > WHOLE * periods or round(periods) < 1:
                raise SceneError(
                    f"geometry.wavelength_{axis}",
                    f"must divide blanket.size_{axis} = {size:g} mm into whole periods on a "
                    f"periodic blanket, got {wavelength:g} mm ({periods:.6g} periods)",
                )
    elif not isinstance(geometry, (HeightMapGap, SelfAffineGap)):
        raise SceneError(
            "blanket.periodic",
            f"needs a periodic geometry (a height map or a sinusoid): a {type(geometry).__name__} "
            "is not periodic on the blanket (repeated, it would be an array of such bodies with "
            "kinks where they meet); use geometry.type = 'height_map' with its heights if that "
            "array is meant",
        )
    reasons = (
        (not grid.is_uniform, "blanket.spacing_x", "needs uniform patches"),
        (scene_parts["edge_elements"] != "constant", "blanket.edge_elements", "has no edges"),
        (
            scene_parts["solver"].operator == "dense",
            "solver.operator",
            "is solved by its circular FFT convolution: use 'auto' or 'fft'",
        ),
        (
            scene_parts["friction"].rolling,
            "friction.regime",
            "takes full sliding and stick and slip (regime = 'sliding' or 'shift'), not "
            "'rolling' (steady rolling's upwind difference runs off the contact's end, which a "
            "period does not have)",
        ),
        (
            scene_parts["subsurface"] is not None,
            "subsurface",
            "has no stresses under the surface yet (their convolution is not periodic)",
        ),
    )
    for failed, key, reason in reasons:
        if failed:
            raise SceneError(key, f"on a periodic blanket: {reason}")
