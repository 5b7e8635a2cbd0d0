"""Shared helpers of the tests: scenes and global norms."""
import numpy as np
from mpi4py import MPI

from contactpetsc.scene import scene_from_text

STEEL = """
[materials.body1]
young_modulus = 2.099e5
poisson_ratio = 0.3
[materials.body2]
young_modulus = 2.099e5
poisson_ratio = 0.3
"""


def hertz_scene(n=20, size=10.16, operator="dense", linear_solver="gmres", rtol=1e-12,
                extra_solver="", radius_x=50.8, radius_y=101.6, force=88960.0, ny=None,
                size_y=None, output="output/test", method="active-set"):
    """The paper's Hertz case on an ``n x ny`` blanket (TOML built here).

    The method defaults to the paper's active set (the reference); pass
    ``method="cg"`` or ``"auto"`` for the constrained CG.
    """
    text = f"""
title = "Hertz {n}"
[geometry]
type = "quadratic"
radius_x = {radius_x}
radius_y = {radius_y}
{STEEL}
[load]
normal_force = {force}
[blanket]
size_x = {size}
size_y = {size_y or size}
patches_x = {n}
patches_y = {ny or n}
[solver]
method = "{method}"
operator = "{operator}"
linear_solver = "{linear_solver}"
rtol = {rtol}
{extra_solver}
[output]
directory = "{output}"
"""
    return scene_from_text(text)


def global_norm(comm, local):
    return float(np.sqrt(comm.allreduce(float(np.sum(np.asarray(local) ** 2)), op=MPI.SUM)))


def to_toml(data, prefix=""):
    """A small TOML writer for test scenes (tables, strings, numbers, booleans, lists)."""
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

    lines = [f"{key} = {value(item)}" for key, item in data.items() if not isinstance(item, dict)]
    for key, item in data.items():
        if isinstance(item, dict):
            name = f"{prefix}.{key}" if prefix else key
            lines.append(f"\n[{name}]")
            lines.append(to_toml(item, name))
    return "\n".join(lines)


def small_scene_dict(output="output/test"):
    """A valid 8 x 8 Hertz scene as a dict (tests mutate it)."""
    return {
        "title": "small",
        "geometry": {"type": "quadratic", "radius_x": 50.8, "radius_y": 101.6},
        "materials": {"body1": {"young_modulus": 2.099e5, "poisson_ratio": 0.3},
                      "body2": {"young_modulus": 2.099e5, "poisson_ratio": 0.3}},
        "load": {"normal_force": 88960.0},
        "blanket": {"size_x": 10.16, "size_y": 10.16, "patches_x": 8, "patches_y": 8},
        "solver": {"operator": "dense", "method": "active-set"},
        "output": {"directory": output},
    }


def roller_scene(nx, ny, size_x=3.2, edge_elements="constant", spacing_y="uniform", operator="auto",
                 slope=0.0, crown_radius="inf", force=26700.0, extra_solver=""):
    """The paper's rigid roller (Rx 50.8 mm, length 12.7 mm) on a steel half-space."""
    text = f"""
title = "roller {nx} x {ny} {edge_elements} {spacing_y}"
[geometry]
type = "cylinder"
radius = 50.8
length = 12.7
slope = {slope}
crown_radius = {crown_radius}
[materials.body1]
rigid = true
[materials.body2]
young_modulus = 2.099e5
poisson_ratio = 0.3
[load]
normal_force = {force}
[blanket]
size_x = {size_x}
size_y = 12.7
patches_x = {nx}
patches_y = {ny}
spacing_y = "{spacing_y}"
edge_elements = "{edge_elements}"
[solver]
operator = "{operator}"
{extra_solver}
"""
    return scene_from_text(text)
