"""Scene builders for the standard cases, as the tables that
:func:`~contactpetsc.scene.scene_from_dict` reads.

Tests, benchmarks and scripts build their scenes here instead of writing
TOML strings: each function returns a fresh dict (change it freely), and
:func:`build` turns it into a validated :class:`~contactpetsc.scene.Scene`.
Units: mm, N, MPa.

    >>> from contactpetsc.builders import build, hertz
    >>> scene = build(hertz(n=64, solver={"operator": "fft"}))
"""

import math

import numpy as np

from .geometry import QuadraticGap
from .grid import Grid
from .scene import scene_from_dict

# the paper's steel: E = 2.099e5 MPa (30.4e6 psi), nu = 0.3
STEEL = {"young_modulus": 2.099e5, "poisson_ratio": 0.3}
RIGID = {"rigid": True}
# the paper's Hertz case (its "Results": Rx = 2 in, Ry = 4 in, 20000 lbf, a 0.4 in blanket)
HERTZ_RADII = (50.8, 101.6)
HERTZ_FORCE = 88960.0
HERTZ_BLANKET = 10.16
# the paper's roller: R = 2 in, length 0.5 in, 6000 lbf
ROLLER_RADIUS = 50.8
ROLLER_LENGTH = 12.7
ROLLER_FORCE = 26700.0


def build(data, **options):
    """The :class:`~contactpetsc.scene.Scene` of a builder's dict (options go to
    ``scene_from_dict``)."""
    return scene_from_dict(data, **options)


def _scene(title, geometry, blanket, force, body1, body2, solver, friction, output, analysis=None):
    data = {
        "title": title,
        "geometry": geometry,
        "materials": {"body1": dict(body1), "body2": dict(body2)},
        "load": {"normal_force": force},
        "blanket": blanket,
    }
    for name, table in (
        ("solver", solver),
        ("friction", friction),
        ("output", output),
        ("analysis", analysis),
    ):
        if table:
            data[name] = dict(table)
    return data


def hertz(
    n=20,
    ny=None,
    size=HERTZ_BLANKET,
    size_y=None,
    radius_x=HERTZ_RADII[0],
    radius_y=HERTZ_RADII[1],
    force=HERTZ_FORCE,
    body1=STEEL,
    body2=STEEL,
    solver=None,
    friction=None,
    output=None,
    title=None,
):
    """Two quadratic bodies, ``f = x^2/(2Rx) + y^2/(2Ry)``: by default the paper's Hertz case on
    ``n x n`` patches."""
    blanket = {"size_x": size, "size_y": size_y or size, "patches_x": n, "patches_y": ny or n}
    geometry = {"type": "quadratic", "radius_x": radius_x, "radius_y": radius_y}
    return _scene(
        title or f"Hertz {n}", geometry, blanket, force, body1, body2, solver, friction, output
    )


def roller(
    nx,
    ny,
    size_x=3.2,
    length=ROLLER_LENGTH,
    radius=ROLLER_RADIUS,
    edge_elements="constant",
    spacing_y="uniform",
    slope=0.0,
    crown_radius=math.inf,
    force=ROLLER_FORCE,
    body2=STEEL,
    solver=None,
    friction=None,
    output=None,
    analysis=None,
    title=None,
):
    """A rigid finite roller (axis along y, sharp ends at ``y = +-length/2``) on an elastic
    half-space."""
    blanket = {
        "size_x": size_x,
        "size_y": length,
        "patches_x": nx,
        "patches_y": ny,
        "spacing_y": spacing_y,
        "edge_elements": edge_elements,
    }
    geometry = {
        "type": "cylinder",
        "radius": radius,
        "length": length,
        "slope": slope,
        "crown_radius": crown_radius,
    }
    return _scene(
        title or f"roller {nx} x {ny} {edge_elements} {spacing_y}",
        geometry,
        blanket,
        force,
        RIGID,
        body2,
        solver,
        friction,
        output,
        analysis,
    )


# a bearing roller (issue 28): 10 mm diameter, 10 mm long, steel on steel, 5 kN
BEARING_RADIUS = 5.0
BEARING_LENGTH = 10.0
BEARING_FORCE = 5000.0
BEARING_STEEL = {"young_modulus": 2.1e5, "poisson_ratio": 0.3}


def bearing(
    nx,
    ny,
    size_x=0.6,
    length=BEARING_LENGTH,
    radius=BEARING_RADIUS,
    force=BEARING_FORCE,
    slices=None,
    body1=BEARING_STEEL,
    body2=BEARING_STEEL,
    solver=None,
    friction=None,
    output=None,
    blanket=None,
    title=None,
    **geometry,
):
    """An elastic steel roller on a steel plane or raceway, its profile, tilt and raceway in
    ``geometry`` (``profile``, ``design_load``, ``slope``, ``raceway_diameter``, ...), cut into
    ``slices`` when given."""
    output = dict(output or {})
    if slices is not None:
        output["slices"] = slices
    return _scene(
        title or f"bearing roller {geometry.get('profile', 'circular')} {nx} x {ny}",
        {"type": "cylinder", "radius": radius, "length": length, **geometry},
        {"size_x": size_x, "size_y": length, "patches_x": nx, "patches_y": ny, **(blanket or {})},
        force,
        body1,
        body2,
        solver,
        friction,
        output,
    )


def flat_punch(
    nx,
    ny,
    length=40.0,
    width=2.0,
    force=1000.0,
    edge_elements="singular",
    body2=STEEL,
    solver=None,
    output=None,
    title=None,
):
    """A rigid flat rectangular punch ``length x width`` (its face is the blanket) on an elastic
    half-space."""
    blanket = {
        "size_x": length,
        "size_y": width,
        "patches_x": nx,
        "patches_y": ny,
        "edge_elements": edge_elements,
    }
    return _scene(
        title or f"flat punch {nx} x {ny}",
        {"type": "flat_punch"},
        blanket,
        force,
        RIGID,
        body2,
        solver,
        None,
        output,
    )


def rough_heights(nx, ny, rms, exponent=1.6, seed=3):
    """A random self-affine height field of ``rms`` (mm) on ``nx x ny`` points: spectrum
    ``|k|^-exponent``."""
    rng = np.random.default_rng(seed)
    k = np.hypot(*np.meshgrid(np.fft.fftfreq(nx), np.fft.fftfreq(ny), indexing="ij"))
    spectrum = (rng.normal(size=k.shape) + 1j * rng.normal(size=k.shape)) * np.where(
        k > 0, k, np.inf
    ) ** -exponent
    heights = np.fft.ifft2(spectrum).real
    return heights * (rms / heights.std())


def rough_surface(
    n,
    rms,
    ny=None,
    size=HERTZ_BLANKET,
    size_y=None,
    radius_x=HERTZ_RADII[0],
    radius_y=HERTZ_RADII[1],
    force=HERTZ_FORCE,
    seed=3,
    body1=STEEL,
    body2=STEEL,
    solver=None,
    friction=None,
    output=None,
    title=None,
):
    """The Hertz bodies with a rough surface of ``rms`` (mm) added: a height map given inline."""
    scene = hertz(
        n,
        ny,
        size,
        size_y,
        radius_x,
        radius_y,
        force,
        body1,
        body2,
        solver,
        friction,
        output,
        title or f"rough {n}",
    )
    blanket = scene["blanket"]
    grid = Grid(blanket["patches_x"], blanket["patches_y"], blanket["size_x"], blanket["size_y"])
    smooth = QuadraticGap(radius_x, radius_y).gap(grid.x[:, None], grid.y[None, :])
    scene["geometry"] = {
        "type": "height_map",
        "heights": smooth + rough_heights(grid.nx, grid.ny, rms, seed=seed),
    }
    return scene


def periodic_rough(n, force, seed=1, hardness=None, size=1.0, **surface):
    """A rigid self-affine surface (issue 29) on a periodic ``size`` x ``size`` mm steel blanket of
    ``n`` x ``n`` patches: ``surface`` overrides the geometry's defaults (H 0.8, rms slope 0.1,
    roll-off 0.25 mm, short cutoff 0.05 mm); ``hardness`` (MPa) caps the pressure."""
    geometry = {
        "type": "self_affine",
        "hurst": 0.8,
        "rms_slope": 0.1,
        "rolloff_wavelength": 0.25,
        "short_cutoff": 0.05,
        "seed": seed,
        **surface,
    }
    if "rms_height" in surface:
        del geometry["rms_slope"]
    materials = {"body1": dict(RIGID), "body2": {"young_modulus": 2.1e5, "poisson_ratio": 0.3}}
    if hardness is not None:
        materials["hardness"] = hardness
    return {
        "title": f"periodic rough {n}",
        "geometry": geometry,
        "materials": materials,
        "load": {"normal_force": force},
        "blanket": {
            "size_x": size,
            "size_y": size,
            "patches_x": n,
            "patches_y": n,
            "periodic": True,
        },
    }


def to_toml(data, prefix=""):
    """A scene table as TOML text (tables, arrays of tables, strings, numbers, booleans, lists,
    infinities): what a scene file of the builders' tables says."""
    import math

    def value(item):
        if isinstance(item, bool):
            return "true" if item else "false"
        if isinstance(item, float) and math.isnan(item):
            return "nan"
        if isinstance(item, float) and math.isinf(item):
            return "inf" if item > 0 else "-inf"
        if isinstance(item, (int, float)):
            return repr(item)
        if isinstance(item, str):
            return '"' + item.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(item, list):
            return "[" + ", ".join(value(v) for v in item) + "]"
        raise TypeError(type(item))

    def tables(item):
        return isinstance(item, list) and item and all(isinstance(v, dict) for v in item)

    lines = [
        f"{key} = {value(item)}"
        for key, item in data.items()
        if not isinstance(item, dict) and not tables(item)
    ]
    for key, item in data.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(item, dict):
            lines.append(f"\n[{name}]")
            lines.append(to_toml(item, name))
        elif tables(item):
            # an array of tables ([[history]])
            for entry in item:
                lines.append(f"\n[[{name}]]")
                lines.append(to_toml(entry, name))
    return "\n".join(lines)
