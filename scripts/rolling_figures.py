#!/usr/bin/env python
"""The pictures of docs/rolling.md (issue 27): the sphere's creep curve against Kalker's linear
theory and saturation, the traction and the stick and slip zones of the rolling sphere and of
the crowned roller, and Carter's traction in the middle of the long roller.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/rolling_figures.py [--out docs/figures]

Each is a solve of a config of configs/ (the creep curve: configs/rolling_sphere.toml over 24
creepages, the normal problem solved once); the numbers the page quotes are printed as JSON.
"""

import argparse
import json
import math
import os
import tomllib

import harness
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402

from contactpetsc.scene import scene_from_dict  # noqa: E402
from contactpetsc.solver import solve  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SELF = MPI.COMM_SELF
# Kalker's C11 at a/b = 1, nu = 0.25 (his table)
KALKER_C11 = 4.12


def config(name, **changes):
    with open(os.path.join(ROOT, "configs", name), "rb") as stream:
        data = tomllib.load(stream)
    data["output"] = {"formats": ["summary"]}
    for key, value in changes.items():
        table, field = key.split(".")
        data.setdefault(table, {})[field] = value
    return data


def creep_curve(out):
    """Fx / mu Fn against the creepage on the sphere (96^2, a/h = 42), with Kalker's linear
    theory G c^2 C11 xi and saturation."""
    creepages = np.concatenate([[1e-6], np.linspace(5e-5, 2.4e-3, 23)])
    first, rows = None, []
    for xi in creepages:
        scene = scene_from_dict(config("rolling_sphere.toml", **{"rolling.creepage": [xi, 0.0]}))
        result = solve(scene, comm=SELF, start=first)
        first = first or result
        block = result.summary.rolling
        rows.append((xi, block.force[0], block.stick_area, block.shear_modulus))
    mu_fn = 0.3 * 1000.0
    c = 0.875 * math.sqrt(1.0)  # Hertz's a = b
    shear = rows[0][3]
    figure, axis = plt.subplots(figsize=(5.5, 3.6))
    xs = np.array([row[0] for row in rows])
    axis.plot(xs * 1e3, [row[1] / mu_fn for row in rows], "o-", ms=3, label="contactpetsc, 96²")
    linear = shear * c**2 * KALKER_C11 * xs / mu_fn
    axis.plot(xs * 1e3, np.where(linear < 1.2, linear, np.nan), ":", label="Kalker's linear theory")
    axis.axhline(1.0, color="grey", linestyle="--", linewidth=0.8, label="saturation μFn")
    axis.set_xlabel("creepage ξ (10⁻³)")
    axis.set_ylabel("Fx / μFn")
    axis.set_title("Steel sphere R 100 mm, 1000 N, μ 0.3, rolling along +x", fontsize=9)
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(out, "rolling_creep_curve.png"), dpi=110)
    plt.close(figure)
    return {"creepage": xs.tolist(), "force_over_mu_fn": [row[1] / mu_fn for row in rows]}


def zones(name, out, title, aspect="equal"):
    """The traction's magnitude over mu p... its x-component and the stick/slip map of a config."""
    scene = scene_from_dict(config(name))
    result = solve(scene, comm=SELF)
    grid = result.grid
    nx, ny = grid.nx, grid.ny
    shape = (nx, ny)
    qx = result.fields["traction_x"].reshape(shape)
    stick = result.fields["stick"].reshape(shape)
    pressure = result.fields["pressure"].reshape(shape)
    extent = [grid.y[0], grid.y[-1], grid.x[0], grid.x[-1]]
    figure, axes = plt.subplots(1, 2, figsize=(9.0, 3.8))
    shown = axes[0].imshow(qx, origin="lower", extent=extent, aspect=aspect, cmap="viridis")
    figure.colorbar(shown, ax=axes[0], label="traction_x (MPa)")
    axes[0].set_title("traction on body 2, x", fontsize=9)
    state = np.where(pressure > 0, np.where(stick == 1.0, 1.0, 0.0), np.nan)
    axes[1].imshow(state, origin="lower", extent=extent, aspect=aspect, cmap="coolwarm_r", vmin=0)
    axes[1].set_title("stick (blue) and slip (red); rolling towards +x (up)", fontsize=9)
    for axis in axes:
        axis.set_xlabel("y (mm)")
        axis.set_ylabel("x (mm)")
    figure.suptitle(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(os.path.join(out, name.replace(".toml", ".png")), dpi=110)
    plt.close(figure)
    block = result.summary.rolling
    return {
        "force": block.force,
        "stick_area": block.stick_area,
        "slip_area": block.slip_area,
        "iterations": block.iterations,
        "linear_iterations": block.linear_iterations,
    }


def carter(out):
    """Carter's traction in the middle of configs/rolling_carter.toml against his closed form
    for the middle slice's own load."""
    result = solve(scene_from_dict(config("rolling_carter.toml")), comm=SELF)
    grid = result.grid
    nx, ny = grid.nx, grid.ny
    j, h = ny // 2, grid.patch_size_x
    pressure = result.fields["pressure"].reshape(nx, ny)[:, j]
    traction = result.fields["traction_x"].reshape(nx, ny)[:, j]
    xi = result.summary.rolling.creepage[0]
    line = pressure.sum() * h
    e_star = 85429.6 / (1.0 - 0.4999**2)
    a = math.sqrt(4 * 500.0 * line / (math.pi * e_star))
    c = a - xi * 500.0 / 0.3
    p0 = 2 * line / (math.pi * a)
    x = np.linspace(-a, a, 801)
    inner = np.where(
        np.abs(x - (a - c)) < c,
        (c / a) * np.sqrt(np.clip(1 - ((x - (a - c)) / c) ** 2, 0, None)),
        0,
    )
    closed = 0.3 * p0 * (np.sqrt(np.clip(1 - (x / a) ** 2, 0, None)) - inner)
    figure, axis = plt.subplots(figsize=(5.5, 3.4))
    axis.step(grid.x, traction, where="mid", label="contactpetsc (a/h = 40)")
    axis.plot(x, closed, label="Carter")
    axis.plot(x, 0.3 * p0 * np.sqrt(np.clip(1 - (x / a) ** 2, 0, None)), ":", label="μp")
    axis.set_xlabel("x (mm), rolling towards +x")
    axis.set_ylabel("traction_x (MPa)")
    axis.set_title(f"Carter in the middle of a 40 mm roller: ξ = {xi:.4g}", fontsize=9)
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(out, "rolling_carter.png"), dpi=110)
    plt.close(figure)
    return {"creepage": xi, "a_middle": a, "c_over_a": c / a}


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=os.path.join(ROOT, "docs", "figures"))
    args = parser.parse_args()
    harness.require_pinned()
    os.makedirs(args.out, exist_ok=True)
    numbers = {
        "creep_curve": creep_curve(args.out),
        "sphere": zones("rolling_sphere.toml", args.out, "Steel sphere, ξ = 5e-4 (0.39 μFn)"),
        "roller": zones(
            "rolling_roller.toml",
            args.out,
            "Crowned rigid roller with sharp ends, ξ = 1.5e-3 (0.52 μFn)",
            aspect="auto",
        ),
        "carter": carter(args.out),
    }
    print(json.dumps(numbers))


if __name__ == "__main__":
    main()
