"""``contactpetsc converge``: one scene solved on refined blankets, with the observed order of every
quantity.

The levels refine the scene's blanket (the same extent) by ``ratio`` along
the chosen axes from the coarsest counts; each level is a normal solve of
the scene (its plan, analyses and ``[subsurface]`` block included, no field
files), and :mod:`contactpetsc.convergence` turns the quantities of the
summaries into observed orders, Richardson-extrapolated values and GCI
bands.  Before any solve the memory of the finest level is estimated and a
study that would not fit is refused.  Collective; rank 0 writes
``convergence.json``, ``convergence.md`` and ``convergence.png``.
"""

import dataclasses
import time

from ..convergence import FORMAL_ORDER, quantities, study
from ..errors import SceneError
from ..geometry import HeightMapGap
from ..memory import check_fits
from ..plan import make_plan
from .files import write_files


def level_counts(grid, levels, ratio, axis, coarsest=None):
    """The ``(nx, ny)`` of each level, coarse to fine."""
    nx0, ny0 = coarsest or (grid.nx, grid.ny)
    counts = []
    for k in range(levels):
        factor = ratio**k
        nx = round(nx0 * factor) if axis in ("x", "both") else nx0
        ny = round(ny0 * factor) if axis in ("y", "both") else ny0
        counts.append((nx, ny))
    return counts


def refined(scene, nx, ny):
    """The scene on ``nx x ny`` patches of the same blanket, writing no files."""
    return dataclasses.replace(scene, grid=dataclasses.replace(scene.grid, nx=nx, ny=ny))


def check_study(scene, counts, comm):
    """Errors before any solve: a refinable geometry, and the finest level's memory. Collective."""
    if isinstance(scene.geometry, HeightMapGap) and len(counts) > 1:
        raise SceneError(
            "geometry.type",
            "converge refines the blanket, so the gap must be a formula: a height map is tied to "
            "its grid",
        )
    finest = refined(scene, *counts[-1])
    return check_fits(
        finest,
        make_plan(finest, comm),
        comm,
        f"the finest level's {counts[-1][0]} x {counts[-1][1]} patches",
    )


def converge(scene, comm, levels=3, ratio=2.0, axis="both", coarsest=None, progress=None):
    """Solve the levels and analyse every quantity. Collective; returns the study's document (a
    dict)."""
    counts = level_counts(scene.grid, levels, ratio, axis, coarsest)
    need = check_study(scene, counts, comm)
    if progress:
        progress(
            f"contactpetsc converge: {scene.title}: {levels} levels, ratio {ratio:g} along {axis}, "
            f"from {counts[0][0]} x {counts[0][1]} to {counts[-1][0]} x {counts[-1][1]} patches "
            f"(the finest about {need / 2**20:.0f} MiB a rank)"
        )
    runs = []
    for k, (nx, ny) in enumerate(counts):
        level_scene = refined(scene, nx, ny)
        result, elapsed = solved(level_scene, comm)
        found = quantities(result.summary)
        runs.append(
            {
                "level": k,
                "patches_x": nx,
                "patches_y": ny,
                "patch_size": _patch_size(level_scene.grid, axis),
                "time": elapsed,
                "method": result.summary.solve.method,
                "quantities": found,
                "reference": result.summary.reference,
                "underresolved": underresolved(result),
            }
        )
        if progress:
            progress(
                f"  level {k}: {nx} x {ny} patches, {elapsed:.2f} s, max pressure "
                f"{found.get('max_pressure', float('nan')):.8g} MPa, approach "
                f"{found.get('approach', float('nan')):.8g} mm"
                + (" (under-resolved)" if runs[-1]["underresolved"] else "")
            )
    return _document(scene, runs, levels, ratio, axis)


def underresolved(result):
    """Whether the solve's contact spans too few patches (``summary.checks.resolution``)."""
    resolution = result.summary.checks.resolution
    return resolution is not None and not resolution.passed


def solved(scene, comm, start=None):
    """One run of a study (the solve, with its subsurface block when the scene asks; from
    ``start``'s state, a warm start, when given); ``(result, seconds)``."""
    from mpi4py import MPI

    from ..solver import solve

    started = time.perf_counter()
    result = solve(scene, comm=comm, start=start)
    return result, comm.allreduce(time.perf_counter() - started, op=MPI.MAX)


def _patch_size(grid, axis):
    if axis == "x":
        return grid.patch_size_x
    if axis == "y":
        return grid.patch_size_y
    return (grid.patch_size_x * grid.patch_size_y) ** 0.5


def _document(scene, runs, levels, ratio, axis):
    names = [
        name for name in runs[-1]["quantities"] if all(name in run["quantities"] for run in runs)
    ]
    document = {
        "scene": scene.title,
        "levels": levels,
        "ratio": ratio,
        "axis": axis,
        "formal_order": FORMAL_ORDER,
        "runs": [
            {key: value for key, value in run.items() if key not in ("quantities", "reference")}
            for run in runs
        ],
        "quantities": {},
    }
    sizes = [run["patch_size"] for run in runs]
    for name in names:
        entry = study([run["quantities"][name] for run in runs], sizes)
        reference = runs[-1]["reference"]
        if (
            name in ("max_pressure", "approach", "contact_area", "semi_axis_x", "semi_axis_y")
            and reference is not None
        ):
            exact = float(getattr(reference, name))
            entry["exact"] = exact
            entry["errors"] = [(value - exact) / exact for value in entry["values"]]
            if entry["extrapolated"] is not None:
                entry["extrapolated_error"] = (entry["extrapolated"] - exact) / exact
        document["quantities"][name] = entry
    return document


def write_study(document, directory, comm):
    """``convergence.json``, ``.md`` and ``.png`` in ``directory`` (rank 0). Collective; returns the
    paths."""
    return write_files(document, directory, comm, "convergence", markdown, _plot, "study")


def markdown(document):
    """The study as a Markdown table: every quantity's values, order, extrapolation and GCI band."""
    runs = document["runs"]
    header = " | ".join(f"{run['patches_x']} x {run['patches_y']}" for run in runs)
    lines = [
        f"# Convergence: {document['scene']}",
        "",
        f"{len(runs)} levels, ratio {document['ratio']:g} along {document['axis']}; observed order "
        f"from the three finest levels (formal order {document['formal_order']:g}); GCI: the "
        "finest value's error band (Roache's safety factor 1.25 when the order is within 10 % of "
        "the formal order, else 3).",
        "",
        f"| quantity | {header} | observed order | triplets' orders | extrapolated | GCI fine | "
        "note |",
        "|---|" + "---|" * (len(runs) + 5),
    ]
    for name, entry in document["quantities"].items():
        values = " | ".join(f"{value:.8g}" for value in entry["values"])
        orders = ", ".join(
            "-" if t["observed_order"] is None else f"{t['observed_order']:.2f}"
            for t in entry["triplets"]
        )
        order = "-" if entry["observed_order"] is None else f"{entry['observed_order']:.3f}"
        extrapolated = "-" if entry["extrapolated"] is None else f"{entry['extrapolated']:.8g}"
        gci = "-" if entry["gci_fine"] is None else f"{entry['gci_fine']:.2e}"
        note = entry["reason"]
        if "extrapolated_error" in entry:
            note += (
                f"; vs exact: finest {entry['errors'][-1]:.2e}, extrapolated "
                f"{entry['extrapolated_error']:.2e}"
            )
        lines.append(
            f"| {name} | {values} | {order} | {orders} | {extrapolated} | {gci} | {note} |"
        )
    lines += [
        "",
        "Times: "
        + ", ".join(f"{run['patches_x']} x {run['patches_y']} {run['time']:.2f} s" for run in runs),
    ]
    return "\n".join(lines) + "\n"


def _plot(document, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots(figsize=(7, 5))
    for name, entry in document["quantities"].items():
        if entry["extrapolated"] is None or entry["extrapolated"] == 0:
            continue
        sizes = entry["patch_size"]
        errors = [
            abs(value - entry["extrapolated"]) / abs(entry["extrapolated"])
            for value in entry["values"]
        ]
        points = [(h, e) for h, e in zip(sizes, errors, strict=True) if e > 0]
        if len(points) < 2:
            continue
        ax.loglog(
            *zip(*points, strict=True), "o-", label=f"{name} (p = {entry['observed_order']:.2f})"
        )
    ax.set_xlabel("patch size (mm)")
    ax.set_ylabel("|value - extrapolated| / |extrapolated|")
    ax.set_title(document["scene"], fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
