#!/usr/bin/env python
"""The pictures and the load curve of docs/rough.md (issue 29): the generated surface of
configs/rough_periodic.toml, its contact maps at two loads and with a hardness cap, the
area-load curve against Persson's small-load slope, the contact clusters against the load.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/rough_figures.py \\
        [--out docs/figures] [--markdown docs/rough_curve.md] [--json docs/rough_curve.json]

The maps are solves of the config (256^2, periodic, exact kernel) in this process; the curves
are two ``contactpetsc sweep --set load.normal_force=...`` runs of it (each load warm-started
from the previous one), without and with ``materials.hardness``, read from their sweep.json.
"""

import json
import math
import os
import tempfile
import tomllib

import harness
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, "configs", "rough_periodic.toml")
# about 2 % and 10 % of the area in contact
MAP_LOADS = (200.0, 1000.0)
HARDNESS = 5000.0  # MPa: capped runs (the mean pressure stays below it)
CURVE_LOADS = np.geomspace(10.0, 3000.0, 12)
# Persson's theory at small loads: A / A0 = kappa p / (E* h'rms), kappa = sqrt(8 / pi)
PERSSON_KAPPA = math.sqrt(8.0 / math.pi)


def config(hardness=None, load=None):
    with open(CONFIG, "rb") as stream:
        data = tomllib.load(stream)
    data["output"] = {"formats": ["summary"]}
    if hardness:
        data["materials"]["hardness"] = hardness
    if load:
        data["load"]["normal_force"] = load
    return data


def solved(data):
    from contactpetsc.scene import scene_from_dict
    from contactpetsc.solver import solve

    return solve(scene_from_dict(data), comm=MPI.COMM_SELF)


def sweep(folder, hardness):
    """The load curve by ``contactpetsc sweep``: ``sweep.json``'s document."""
    from contactpetsc.builders import to_toml

    name = "capped" if hardness else "elastic"
    toml = os.path.join(folder, f"{name}.toml")
    with open(toml, "w") as stream:
        stream.write(to_toml(config(hardness)))
    values = ",".join(f"{load:.6g}" for load in CURVE_LOADS)
    out = os.path.join(folder, name)
    command = harness.contactpetsc(
        "sweep", toml, "--set", f"load.normal_force={values}", "--output", out
    )
    _, _, completed = harness.run(command)
    if completed.returncode:
        raise RuntimeError(completed.stderr[-2000:])
    with open(os.path.join(out, "sweep.json")) as stream:
        return json.load(stream)


def maps(out):
    """The surface, the contact at the two loads, and the capped contact at the larger one."""
    elastic = [solved(config(load=load)) for load in MAP_LOADS]
    capped = solved(config(HARDNESS, MAP_LOADS[1]))
    grid = elastic[0].grid
    extent = [0, grid.size_y, 0, grid.size_x]
    heights = -elastic[0].fields["initial_gap"]
    heights = 1e3 * (heights - heights.mean())
    figure, axes = plt.subplots(1, 4, figsize=(15, 3.9), constrained_layout=True)
    shown = axes[0].imshow(heights, origin="lower", extent=extent, cmap="terrain")
    figure.colorbar(shown, ax=axes[0], shrink=0.8, label="height, µm")
    axes[0].set_title("generated surface\n(H 0.8, h′rms 0.1, 256²)", fontsize=10)
    for axis, result in zip(axes[1:3], elastic, strict=True):
        pressure = np.where(result.contact, result.pressure, np.nan)
        shown = axis.imshow(pressure, origin="lower", extent=extent, cmap="inferno")
        figure.colorbar(shown, ax=axis, shrink=0.8, label="pressure, MPa")
        rough = result.summary.rough
        axis.set_title(
            f"{result.scene.normal_force:g} N: {100 * rough.relative_area:.1f} % in contact,\n"
            f"{rough.clusters} spots",
            fontsize=10,
        )
    plastic = capped.pressure >= HARDNESS * (1 - 1e-12)
    state = np.where(plastic, 2.0, np.where(capped.contact, 1.0, np.nan))
    axes[3].imshow(state, origin="lower", extent=extent, cmap="coolwarm", vmin=0.5, vmax=2.5)
    block = capped.summary.plastic
    axes[3].set_title(
        f"{MAP_LOADS[1]:g} N, H {HARDNESS:g} MPa: {100 * capped.summary.rough.relative_area:.1f} "
        f"% in contact,\n{100 * block.plastic_area / grid.size_x / grid.size_y:.1f} % at the cap "
        "(red), elastic (blue)",
        fontsize=10,
    )
    for axis in axes:
        axis.set_xlabel("y, mm")
    axes[0].set_ylabel("x, mm")
    path = os.path.join(out, "rough_maps.png")
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path, elastic, capped


def curves(out, elastic, capped):
    """Relative area against p / (E* h'rms) with Persson's slope; the clusters against the load."""
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.0), constrained_layout=True)
    for document, label, style in ((elastic, "elastic", "o-"), (capped, "H 5000 MPa", "s--")):
        runs = [run["quantities"] for run in document["runs"] if "error" not in run]
        x = [run["rough_mean_pressure_over_slope"] for run in runs]
        left.plot(x, [run["rough_relative_area"] for run in runs], style, label=label)
        if document is elastic:
            loads = [run["values"]["load.normal_force"] for run in document["runs"]]
            right.loglog(loads, [run["rough_clusters"] for run in runs], "o-", label="spots")
            right.loglog(
                loads,
                [run["rough_largest_cluster"] for run in runs],
                "s-",
                label="largest spot, patches",
            )
    line = np.array([0.0, 0.12])
    left.plot(line, PERSSON_KAPPA * line, "k:", label="Persson: κ = √(8/π)")
    # the fully plastic limit of the capped curve: A / A0 = p / H, p = x E* h'rms
    blanket = config()["blanket"]
    first = elastic["runs"][0]
    mean = first["values"]["load.normal_force"] / (blanket["size_x"] * blanket["size_y"])
    stiffness = mean / first["quantities"]["rough_mean_pressure_over_slope"]  # E* h'rms, MPa
    left.plot(line, line * stiffness / HARDNESS, "C1:", label="all at the cap: A / A0 = p̄ / H")
    left.set_xlabel("p̄ / (E* h′rms)")
    left.set_ylabel("A / A0")
    left.set_xlim(0, None)
    left.set_ylim(0, None)
    left.legend()
    left.set_title("area-load curve (256², `contactpetsc sweep`)")
    right.set_xlabel("load, N")
    right.legend()
    right.set_title("contact clusters")
    path = os.path.join(out, "rough_area_load.png")
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _table(elastic, capped):
    rows, records = [], []
    pairs = zip(elastic["runs"], capped["runs"], strict=True)
    for free, held in pairs:
        load = free["values"]["load.normal_force"]
        q, h = free["quantities"], held.get("quantities", {})
        kappa = q["rough_relative_area"] / q["rough_mean_pressure_over_slope"]
        rows.append(
            [
                f"{load:.4g}",
                f"{q['rough_mean_pressure_over_slope']:.4f}",
                f"{q['rough_relative_area']:.4f}",
                f"{kappa:.3f}",
                f"{q['rough_clusters']:.0f}",
                f"{q['rough_largest_cluster']:.0f}",
                f"{q['rough_mean_gap'] * 1e3:.3f}",
                free["start"],
                f"{free['time']:.2f}",
                f"{h.get('rough_relative_area', float('nan')):.4f}",
                f"{h.get('plastic_area', float('nan')):.4f}",
            ]
        )
        records.append({"load": load, "elastic": free, "capped": held})
    return rows, records


def main():
    parser = harness.parser(__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=os.path.join(ROOT, "docs", "figures"))
    args = parser.parse_args()
    harness.require_pinned()
    os.makedirs(args.out, exist_ok=True)
    with tempfile.TemporaryDirectory() as folder:
        elastic, capped = sweep(folder, None), sweep(folder, HARDNESS)
    print(maps(args.out)[0])
    print(curves(args.out, elastic, capped))
    rows, records = _table(elastic, capped)
    headers = [
        "load N",
        "p̄/(E* h′rms)",
        "A/A0",
        "A/A0 over p̄/(E* h′rms)",
        "spots",
        "largest spot (patches)",
        "mean gap µm",
        "start",
        "time s",
        "A/A0 with H 5000 MPa",
        "plastic area mm²",
    ]
    text = (
        "`scripts/rough_figures.py`: `configs/rough_periodic.toml` (256², periodic, exact kernel) "
        "by `contactpetsc sweep --set load.normal_force=...`, each load warm-started from the "
        "previous one; the capped column the same sweep with `materials.hardness = 5000`. "
        f"Persson's small-load slope is κ = √(8/π) = {PERSSON_KAPPA:.3f}."
    )
    harness.write(
        args, "Area-load curve of a generated rough surface", text, headers, rows, records
    )


if __name__ == "__main__":
    main()
