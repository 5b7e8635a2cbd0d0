"""Regenerate the paper's figures from the scenes in configs/.

    python scripts/paper_figures.py                 # every figure, into docs/figures/
    python scripts/paper_figures.py --only fig06a   # the figures whose name starts so
    python scripts/paper_figures.py --list

Each figure solves its scene (one process; run it under mpiexec to share
the work) and writes ``<name>.png``; the key numbers of every scene go to
``docs/figures/numbers.json`` and ``docs/figures/numbers.md`` (the table of
docs/paper_scenes.md).  Needs matplotlib (``pip install .[figures]``).
"""

import argparse
import dataclasses
import json
import math
import os
import sys
import time

import harness
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from mpi4py import MPI

from contactpetsc import load_scene, solve
from contactpetsc.materials import contact_modulus
from contactpetsc.reference import hertz_elliptic
from contactpetsc.scene import Friction

matplotlib.use("Agg")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

COMM = MPI.COMM_WORLD
DEFAULT_OUT = os.path.join(ROOT, "docs", "figures")
NUMBERS_START, NUMBERS_END = "<!-- numbers:start", "<!-- numbers:end -->"
ROOT_RANK = COMM.Get_rank() == 0
CONFIGS = os.path.join(ROOT, "configs")


def config(name):
    return load_scene(os.path.join(CONFIGS, name), comm=COMM)


def centre_index(coordinates, value=0.0):
    return int(np.argmin(np.abs(np.asarray(coordinates) - value)))


def pressure_map(ax, result, field="pressure", label="p (MPa)", boundary=True, log=False):
    grid = result.grid
    values = result.allgather(field)
    shown = np.where(values > 0, values, np.nan)
    norm = matplotlib.colors.LogNorm() if log else None
    mesh = ax.pcolormesh(
        grid.x_edges, grid.y_edges, shown.T, shading="flat", cmap="viridis", norm=norm
    )
    plt.colorbar(mesh, ax=ax, label=label)
    if boundary and result.boundary_points is not None and len(result.boundary_points):
        points = result.boundary_points
        ax.plot(points[:, 0], points[:, 1], "r.", ms=3, label="boundary fit, eqs. (31)-(32)")
        ax.legend(loc="lower right", fontsize=7, framealpha=0.6)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal" if grid.size_y < 2 * grid.size_x else "auto")
    return values


def numbers(result, **extra):
    summary = result.summary
    row = {
        "title": summary.normal.title,
        "grid": summary.discretization.grid,
        "max_pressure": summary.normal.max_pressure,
        "approach": summary.normal.approach,
        "contact_area": summary.normal.contact_area,
        "semi_axis_x": summary.normal.semi_axis_x,
        "semi_axis_y": summary.normal.semi_axis_y,
        "load_error": summary.normal.load_error,
        "wall_time": summary.solve.wall_time,
    }
    boundary = summary.contact_boundary
    row["boundary_semi_axis_x"] = boundary.semi_axis_x if boundary is not None else None
    if summary.stress_intensity is not None:
        row["stress_intensity_max"] = [
            summary.stress_intensity.max_lower,
            summary.stress_intensity.max_upper,
        ]
    if summary.critical_slope is not None:
        row["critical_slope"] = summary.critical_slope.value
    row.update(extra)
    return row


# -- the figures ------------------------------------------------------------


def fig04_hertz(out):
    scene = config("hertz.toml")
    result = solve(scene, comm=COMM)
    geometry = scene.geometry
    exact = hertz_elliptic(
        geometry.curvature_x,
        geometry.curvature_y,
        scene.normal_force,
        contact_modulus(scene.body1, scene.body2),
    )
    grid = result.grid
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    pressure = pressure_map(axes[0], result)
    angle = np.linspace(0, 2 * np.pi, 200)
    axes[0].plot(
        exact.semi_axis_x * np.cos(angle),
        exact.semi_axis_y * np.sin(angle),
        "w-",
        lw=1,
        label="Hertz",
    )
    ellipse = result.summary.contact_boundary.ellipse
    axes[0].plot(
        ellipse.centre[0] + ellipse.semi_axis_x * np.cos(angle),
        ellipse.centre[1] + ellipse.semi_axis_y * np.sin(angle),
        "r--",
        lw=1,
        label="fitted ellipse",
    )
    axes[0].legend(loc="upper right", fontsize=7)
    axes[0].set_title("Fig. 4a-b: pressure and contact region (20 x 20)")
    j = centre_index(grid.y)
    i = centre_index(grid.x)
    fine_x = np.linspace(grid.x_edges[0], grid.x_edges[-1], 400)
    fine_y = np.linspace(grid.y_edges[0], grid.y_edges[-1], 400)
    axes[1].plot(fine_x, exact.pressure(fine_x, grid.y[j]), "k-", label="Hertz")
    axes[1].plot(grid.x, pressure[:, j], "s", label="present")
    axes[1].set_title(f"Fig. 4c: along x at y = {grid.y[j]:.3g} mm")
    axes[2].plot(fine_y, exact.pressure(grid.x[i], fine_y), "k-", label="Hertz")
    axes[2].plot(grid.y, pressure[i, :], "s", label="present")
    axes[2].set_title(f"Fig. 4d: along y at x = {grid.x[i]:.3g} mm")
    for ax, name in ((axes[1], "x"), (axes[2], "y")):
        ax.set_xlabel(f"{name} (mm)")
        ax.set_ylabel("p (MPa)")
        ax.legend()
    save(fig, out, "fig04_hertz")
    reference = result.summary.reference
    return numbers(
        result,
        exact_max_pressure=exact.max_pressure,
        exact_approach=exact.approach,
        exact_semi_axes=[exact.semi_axis_x, exact.semi_axis_y],
        error_max_pressure=reference.error_max_pressure,
        error_boundary_semi_axes=[
            reference.error_boundary_semi_axis_x,
            reference.error_boundary_semi_axis_y,
        ],
        error_patch_semi_axes=[reference.error_semi_axis_x, reference.error_semi_axis_y],
    )


def _with_and_without_friction(name):
    scene = config(name)
    sliding = solve(scene, comm=COMM)
    plain = solve(dataclasses.replace(scene, friction=Friction()), comm=COMM)
    return scene, sliding, plain


def fig04e_hertz_friction(out):
    scene, sliding, plain = _with_and_without_friction("hertz_friction.toml")
    grid = sliding.grid
    j = centre_index(grid.y)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(grid.x, plain.allgather("pressure")[:, j], "s-", ms=3, label="frictionless")
    ax.plot(
        grid.x,
        sliding.allgather("pressure")[:, j],
        "o-",
        ms=3,
        label=f"mu = {scene.friction.coefficient}",
    )
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("p (MPa)")
    ax.set_title("Fig. 4e: along the x axis, with and without friction")
    ax.legend()
    save(fig, out, "fig04e_hertz_friction")
    friction = sliding.summary.friction
    return numbers(
        sliding,
        max_pressure_shift=friction.max_pressure_shift,
        pressure_centre_shift=friction.pressure_centre_shift,
        frictionless_max_pressure=plain.summary.normal.max_pressure,
    )


def _roller_figure(result, out, name, title, line_field="pressure"):
    grid = result.grid
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    pressure_map(axes[0], result, log=True)
    axes[0].set_title(title)
    i = centre_index(grid.x)
    values = result.allgather(line_field)
    axes[1].plot(grid.y, values[i, :], "o-", ms=3, label=f"{line_field} at x = {grid.x[i]:.3g} mm")
    axes[1].set_xlabel("y (mm)")
    axes[1].set_ylabel("MPa")
    axes[1].set_title("along the roller's axis")
    axes[1].legend()
    save(fig, out, name)


def fig05_roller_graded(out):
    result = solve(config("fig05_roller_graded.toml"), comm=COMM)
    _roller_figure(
        result, out, "fig05_roller_graded", "Fig. 5: aligned roller, graded patches (log colour)"
    )
    return numbers(result)


def _singular_figure(result, out, name, title):
    grid = result.grid
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8))
    pressure_map(axes[0], result, field="pressure_coefficient", label="p' (MPa)")
    axes[0].set_title(title)
    i = centre_index(grid.x)
    axes[1].plot(grid.y, result.allgather("pressure_coefficient")[i, :], "o-", ms=3, label="p'")
    axes[1].plot(
        grid.y, result.allgather("pressure")[i, :], "s-", ms=3, label="p = p' l / sqrt(l^2 - y^2)"
    )
    axes[1].set_xlabel("y (mm)")
    axes[1].set_ylabel("MPa")
    axes[1].set_title(f"centre line x = {grid.x[i]:.3g} mm (Fig. 3b)")
    axes[1].legend()
    intensity = result.summary.stress_intensity
    axes[2].plot(intensity.x, intensity.lower, "o-", ms=3, label="end y = -l")
    axes[2].plot(intensity.x, intensity.upper, "s--", ms=3, label="end y = +l")
    axes[2].set_xlabel("x (mm)")
    axes[2].set_ylabel("K (MPa mm^0.5)")
    axes[2].set_title("stress intensity factor along the ends")
    axes[2].legend()
    save(fig, out, name)


def fig06a_roller_singular(out):
    result = solve(config("fig06a_roller_singular.toml"), comm=COMM)
    _singular_figure(result, out, "fig06a_roller_singular", "Fig. 6a: p' of the aligned roller")
    return numbers(result)


def fig06b_roller_crowned(out):
    result = solve(config("fig06b_roller_crowned.toml"), comm=COMM)
    _singular_figure(result, out, "fig06b_roller_crowned", "Fig. 6b: p', crown Ry = -762 mm")
    return numbers(result)


def fig06c_crowning_sweep(out):
    """The crowning sweep as `contactpetsc sweep` builds it (studies.sweep_scenes), with the
    centre-line p'."""
    import tomllib

    from contactpetsc.studies import shown, sweep_scenes

    path = os.path.join(CONFIGS, "fig06a_roller_singular.toml")
    with open(path, "rb") as stream:
        data = tomllib.load(stream)
    settings = [("geometry.crown_radius", [math.inf, 5080.0, 2540.0, 1270.0, 762.0])]
    fig, ax = plt.subplots(figsize=(7, 4.8))
    edge_values = {}
    for values, crowned in sweep_scenes(data, settings, CONFIGS, path, COMM):
        result = solve(crowned, comm=COMM)
        grid = result.grid
        i = centre_index(grid.x)
        line = result.allgather("pressure_coefficient")[i, :]
        crown = values["geometry.crown_radius"]
        label = "Ry = inf" if math.isinf(crown) else f"Ry = {shown(crown)} mm"
        ax.plot(grid.y, line, "-", label=label)
        edge_values[label] = result.summary.stress_intensity.max_upper
    ax.set_xlabel("y (mm)")
    ax.set_ylabel("p' (MPa)")
    ax.set_title("Fig. 6c: centre-line p' for crown radii Ry > 0")
    ax.legend()
    save(fig, out, "fig06c_crowning_sweep")
    return {
        "title": "Centre-line p' against crowning (Fig. 6c)",
        "edge_stress_intensity": edge_values,
        "command": "contactpetsc sweep configs/fig06a_roller_singular.toml "
        "--set geometry.crown_radius=inf,5080,2540,1270,762",
    }


def fig07_rubber(out):
    rows = []
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8), gridspec_kw={"width_ratios": [1, 2.2, 1]})
    short = solve(config("fig07a_rubber_short_roller.toml"), comm=COMM)
    long = solve(config("fig07b_rubber_long_roller.toml"), comm=COMM)
    for ax, result, title in (
        (axes[0], short, "Fig. 7a: contact region, l = 12.7 mm"),
        (axes[1], long, "Fig. 7b: contact region, l = 139.7 mm"),
    ):
        contact = result.allgather("contact")
        grid = result.grid
        ax.pcolormesh(
            grid.x_edges, grid.y_edges, contact.T, shading="flat", cmap="Greys", vmin=0, vmax=1.5
        )
        points = result.boundary_points
        ax.plot(points[:, 0], points[:, 1], "r.", ms=3, label="boundary fit")
        ax.set_title(title)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.legend(fontsize=7)
        rows.append(numbers(result))
    pressure_map(axes[2], short, boundary=False)
    axes[2].set_title("Fig. 7c: pressure, case (a), constant patches")
    save(fig, out, "fig07_rubber")
    return rows


def _friction_roller(out, name, figure):
    scene, sliding, plain = _with_and_without_friction(name)
    grid = sliding.grid
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8))
    pressure_map(axes[0], sliding, log=True)
    axes[0].set_title(
        f"Fig. {figure}: mu = {scene.friction.coefficient}, sliding direction "
        f"{scene.friction.sliding_direction:g} deg"
    )
    i, j = centre_index(grid.x), centre_index(grid.y)
    axes[1].plot(grid.x, plain.allgather("pressure")[:, j], "s-", ms=3, label="frictionless")
    axes[1].plot(grid.x, sliding.allgather("pressure")[:, j], "o-", ms=3, label="sliding")
    axes[1].set_xlabel("x (mm)")
    axes[1].set_title(f"across the axis, y = {grid.y[j]:.3g} mm")
    axes[2].plot(grid.y, plain.allgather("pressure")[i, :], "s-", ms=3, label="frictionless")
    axes[2].plot(grid.y, sliding.allgather("pressure")[i, :], "o-", ms=3, label="sliding")
    axes[2].set_xlabel("y (mm)")
    axes[2].set_title(f"along the axis, x = {grid.x[i]:.3g} mm")
    for ax in axes[1:]:
        ax.set_ylabel("p (MPa)")
        ax.legend()
    save(fig, out, f"fig{figure:02d}_{os.path.splitext(name)[0]}")
    friction = sliding.summary.friction
    p = sliding.allgather("pressure")
    ends = [float(p[:, 0].sum() * grid.patch_size_x), float(p[:, -1].sum() * grid.patch_size_x)]
    # the peak of the middle section (the maximum itself sits at an end, where a tie between
    # the two ends makes its location jump)
    peak_shift = float(
        grid.x[np.argmax(p[:, j])] - grid.x[np.argmax(plain.allgather("pressure")[:, j])]
    )
    return numbers(
        sliding,
        pressure_centre_shift=friction.pressure_centre_shift,
        middle_peak_shift_x=peak_shift,
        end_line_loads=ends,
    )


def fig08_friction_across(out):
    return _friction_roller(out, "cylinder_friction_across.toml", 8)


def fig09_friction_along(out):
    return _friction_roller(out, "cylinder_friction_along.toml", 9)


def _tilted(out, name, figure):
    result = solve(config(name), comm=COMM)
    grid = result.grid
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    pressure_map(axes[0], result, log=True)
    axes[0].set_title(f"Fig. {figure}: slope {result.scene.geometry.slope:g} (log colour)")
    contact = result.allgather("contact")
    axes[1].pcolormesh(
        grid.x_edges, grid.y_edges, contact.T, shading="flat", cmap="Greys", vmin=0, vmax=1.5
    )
    points = result.boundary_points
    axes[1].plot(points[:, 0], points[:, 1], "r.", ms=3)
    slope = result.summary.critical_slope
    note = f"; critical slope {slope.value:.5f}" if slope is not None else ""
    axes[1].set_title(f"contact region{note}")
    axes[1].set_xlabel("x (mm)")
    save(fig, out, f"fig{figure}_{os.path.splitext(name)[0][6:]}")
    return numbers(result)


def fig10_tilted_0003(out):
    return _tilted(out, "fig10_roller_tilted_003.toml", 10)


def fig11_tilted_0006(out):
    return _tilted(out, "fig11_roller_tilted_006.toml", 11)


def fig12_conical(out):
    result = solve(config("fig12_conical_roller.toml"), comm=COMM)
    _roller_figure(
        result,
        out,
        "fig12_conical_roller",
        "Fig. 12: conical roller, R 5.08 -> 12.7 mm (log colour)",
    )
    p = result.allgather("pressure")
    ends = [float(p[:, 0].max()), float(p[:, -1].max())]
    return numbers(result, end_max_pressures=ends)


FIGURES = {
    function.__name__: function
    for function in (
        fig04_hertz,
        fig04e_hertz_friction,
        fig05_roller_graded,
        fig06a_roller_singular,
        fig06b_roller_crowned,
        fig06c_crowning_sweep,
        fig07_rubber,
        fig08_friction_across,
        fig09_friction_along,
        fig10_tilted_0003,
        fig11_tilted_0006,
        fig12_conical,
    )
}


def save(fig, out, name):
    fig.tight_layout()
    if ROOT_RANK:
        fig.savefig(os.path.join(out, f"{name}.png"), dpi=110)
    plt.close(fig)


def write_numbers(out, table):
    if not ROOT_RANK:
        return
    path = os.path.join(out, "numbers.json")
    previous = {}
    if os.path.exists(path):
        with open(path) as stream:
            previous = json.load(stream)
    previous.update(table)
    with open(path, "w") as stream:
        json.dump(previous, stream, indent=2, default=float)
        stream.write("\n")
    lines = [
        "| figure | scene | grid | max p (MPa) | approach (mm) | half-width x (mm) | extra |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in sorted(previous):
        rows = previous[name] if isinstance(previous[name], list) else [previous[name]]
        for row in rows:
            if "max_pressure" not in row:
                extra = ", ".join(
                    f"{k} {v:.4g}" for k, v in row.get("edge_stress_intensity", {}).items()
                )
                lines.append(f"| {name} | {row['title']} | | | | | K at the end: {extra} |")
                continue
            extra = []
            if row.get("stress_intensity_max"):
                extra.append(
                    "K max {:.4g} / {:.4g} MPa mm^0.5".format(*row["stress_intensity_max"])
                )
            if row.get("critical_slope"):
                extra.append(f"critical slope {row['critical_slope']:.5f}")
            if row.get("error_boundary_semi_axes"):
                extra.append(
                    "fit error a, b {:.2%}, {:.2%}".format(*row["error_boundary_semi_axes"])
                )
            if row.get("max_pressure_shift"):
                extra.append("peak shift ({:.3g}, {:.3g}) mm".format(*row["max_pressure_shift"]))
            if "middle_peak_shift_x" in row:
                extra.append(f"middle-section peak shift {row['middle_peak_shift_x']:+.3g} mm in x")
            if row.get("pressure_centre_shift") and "middle_peak_shift_x" in row:
                extra.append(
                    "pressure-centre shift ({:+.3g}, {:+.3g}) mm".format(
                        *row["pressure_centre_shift"]
                    )
                )
            if row.get("end_line_loads"):
                extra.append("end line loads {:.4g} / {:.4g} N/mm".format(*row["end_line_loads"]))
            if row.get("end_max_pressures"):
                extra.append("end max p {:.4g} / {:.4g} MPa".format(*row["end_max_pressures"]))
            half = (
                row["boundary_semi_axis_x"]
                if row.get("boundary_semi_axis_x")
                else row["semi_axis_x"]
            )
            lines.append(
                f"| {name} | {row['title']} | {row['grid'][0]} x {row['grid'][1]} | "
                f"{row['max_pressure']:.5g} | {row['approach']:.5g} | {half:.4g} | "
                f"{'; '.join(extra)} |"
            )
    with open(os.path.join(out, "numbers.md"), "w") as stream:
        stream.write("\n".join(lines) + "\n")
    page = os.path.join(ROOT, "docs", "paper_scenes.md")
    if os.path.abspath(out) == os.path.abspath(DEFAULT_OUT) and os.path.exists(page):
        with open(page) as stream:
            text = stream.read()
        start, end = text.find(NUMBERS_START), text.find(NUMBERS_END)
        if start >= 0 and end > start:
            text = text[: text.index("\n", start) + 1] + "\n".join(lines) + "\n" + text[end:]
            with open(page, "w") as stream:
                stream.write(text)


def main(argv=None):
    harness.require_pinned()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--only", nargs="*", default=None, help="figure names (prefixes) to make")
    parser.add_argument(
        "--out",
        default=DEFAULT_OUT,
        help="output directory (the default also refreshes the table of docs/paper_scenes.md)",
    )
    parser.add_argument("--list", action="store_true")
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(FIGURES))
        return 0
    chosen = [
        name for name in FIGURES if args.only is None or any(name.startswith(p) for p in args.only)
    ]
    if not chosen:
        parser.error(f"no figure matches {args.only}; --list shows them")
    if ROOT_RANK:
        os.makedirs(args.out, exist_ok=True)
    table = {}
    for name in chosen:
        started = time.perf_counter()
        table[name] = FIGURES[name](args.out)
        if ROOT_RANK:
            print(f"{name}: {time.perf_counter() - started:.1f} s", flush=True)
    write_numbers(args.out, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
