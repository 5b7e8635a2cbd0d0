"""``contactpetsc converge``: one scene solved on refined blankets, with the observed order of every quantity.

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
import json
import os
import time

from .convergence import FORMAL_ORDER, quantities, study
from .errors import BlanketTooSmallError, ConvergenceError, SceneError, UnderResolvedError
from .geometry import HeightMapGap
from .memory import check_fits
from .plan import make_plan


def level_counts(grid, levels, ratio, axis, coarsest=None):
    """The ``(nx, ny)`` of each level, coarse to fine."""
    nx0, ny0 = coarsest or (grid.nx, grid.ny)
    counts = []
    for k in range(levels):
        factor = ratio ** k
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
        raise SceneError("geometry.type", "converge refines the blanket, so the gap must be a formula: a height "
                                          "map is tied to its grid")
    finest = refined(scene, *counts[-1])
    return check_fits(finest.grid, make_plan(finest, comm), comm,
                      f"the finest level's {counts[-1][0]} x {counts[-1][1]} patches")


def converge(scene, comm, levels=3, ratio=2.0, axis="both", coarsest=None, progress=None):
    """Solve the levels and analyse every quantity. Collective; returns the study's document (a dict)."""
    counts = level_counts(scene.grid, levels, ratio, axis, coarsest)
    need = check_study(scene, counts, comm)
    if progress:
        progress(f"contactpetsc converge: {scene.title}: {levels} levels, ratio {ratio:g} along {axis}, from "
                 f"{counts[0][0]} x {counts[0][1]} to {counts[-1][0]} x {counts[-1][1]} patches (the finest about "
                 f"{need / 2 ** 20:.0f} MiB a rank)")
    runs = []
    for k, (nx, ny) in enumerate(counts):
        level_scene = refined(scene, nx, ny)
        result, elapsed = _solved(level_scene, comm)
        found = quantities(result.summary)
        runs.append({"level": k, "patches_x": nx, "patches_y": ny, "patch_size": _patch_size(level_scene.grid, axis),
                     "time": elapsed, "method": result.summary.solve.method, "quantities": found,
                     "reference": result.summary.reference, "underresolved": _underresolved(result)})
        if progress:
            progress(f"  level {k}: {nx} x {ny} patches, {elapsed:.2f} s, max pressure "
                     f"{found.get('max_pressure', float('nan')):.8g} MPa, approach {found.get('approach', float('nan')):.8g} mm"
                     + (" (under-resolved)" if runs[-1]["underresolved"] else ""))
    return _document(scene, runs, levels, ratio, axis)


def _underresolved(result):
    """Whether the solve's contact spans too few patches (``summary.checks.resolution``)."""
    resolution = result.summary.checks.resolution
    return resolution is not None and not resolution.passed


def _solved(scene, comm):
    """One run of a study (the solve, with its subsurface block when the scene asks); ``(result, seconds)``."""
    from mpi4py import MPI

    from .solver import solve

    started = time.perf_counter()
    result = solve(scene, comm=comm)
    return result, comm.allreduce(time.perf_counter() - started, op=MPI.MAX)


def _patch_size(grid, axis):
    if axis == "x":
        return grid.patch_size_x
    if axis == "y":
        return grid.patch_size_y
    return (grid.patch_size_x * grid.patch_size_y) ** 0.5


def _document(scene, runs, levels, ratio, axis):
    names = [name for name in runs[-1]["quantities"] if all(name in run["quantities"] for run in runs)]
    document = {"scene": scene.title, "levels": levels, "ratio": ratio, "axis": axis, "formal_order": FORMAL_ORDER,
                "runs": [{key: value for key, value in run.items() if key not in ("quantities", "reference")}
                         for run in runs],
                "quantities": {}}
    sizes = [run["patch_size"] for run in runs]
    for name in names:
        entry = study([run["quantities"][name] for run in runs], sizes)
        reference = runs[-1]["reference"]
        if name in ("max_pressure", "approach", "contact_area", "semi_axis_x", "semi_axis_y") and reference is not None:
            exact = float(getattr(reference, name))
            entry["exact"] = exact
            entry["errors"] = [(value - exact) / exact for value in entry["values"]]
            if entry["extrapolated"] is not None:
                entry["extrapolated_error"] = (entry["extrapolated"] - exact) / exact
        document["quantities"][name] = entry
    return document


def write_study(document, directory, comm):
    """``convergence.json``, ``.md`` and ``.png`` in ``directory`` (rank 0). Collective; returns the paths."""
    return _write_files(document, directory, comm, "convergence", markdown, _plot, "study")


def _write_files(document, directory, comm, stem, to_markdown, plot, what):
    """``<stem>.json``, ``.md`` (``to_markdown``) and ``.png`` (``plot``) on rank 0; errors raised on every rank."""
    paths = [os.path.join(directory, f"{stem}.{suffix}") for suffix in ("json", "md", "png")]
    error = None
    if comm.Get_rank() == 0:
        try:
            os.makedirs(directory, exist_ok=True)
            with open(paths[0], "w") as stream:
                json.dump(document, stream, indent=1)
            with open(paths[1], "w") as stream:
                stream.write(to_markdown(document))
            plot(document, paths[2])
        except OSError as failure:
            error = str(failure)
    error = comm.bcast(error, root=0)
    if error:
        from .io import OutputError

        raise OutputError(f"cannot write the {what} to {directory!r}: {error}")
    return paths


def markdown(document):
    """The study as a Markdown table: every quantity's values, order, extrapolation and GCI band."""
    runs = document["runs"]
    header = " | ".join(f"{run['patches_x']} x {run['patches_y']}" for run in runs)
    lines = [f"# Convergence: {document['scene']}", "",
             f"{len(runs)} levels, ratio {document['ratio']:g} along {document['axis']}; observed order from the "
             f"three finest levels (formal order {document['formal_order']:g}); GCI: the finest value's error band "
             f"(Roache's safety factor 1.25 when the order is within 10 % of the formal order, else 3).", "",
             f"| quantity | {header} | observed order | triplets' orders | extrapolated | GCI fine | note |",
             "|---|" + "---|" * (len(runs) + 5)]
    for name, entry in document["quantities"].items():
        values = " | ".join(f"{value:.8g}" for value in entry["values"])
        orders = ", ".join("-" if t["observed_order"] is None else f"{t['observed_order']:.2f}"
                           for t in entry["triplets"])
        order = "-" if entry["observed_order"] is None else f"{entry['observed_order']:.3f}"
        extrapolated = "-" if entry["extrapolated"] is None else f"{entry['extrapolated']:.8g}"
        gci = "-" if entry["gci_fine"] is None else f"{entry['gci_fine']:.2e}"
        note = entry["reason"]
        if "extrapolated_error" in entry:
            note += f"; vs exact: finest {entry['errors'][-1]:.2e}, extrapolated {entry['extrapolated_error']:.2e}"
        lines.append(f"| {name} | {values} | {order} | {orders} | {extrapolated} | {gci} | {note} |")
    lines += ["", "Times: " + ", ".join(f"{run['patches_x']} x {run['patches_y']} {run['time']:.2f} s" for run in runs)]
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
        errors = [abs(value - entry["extrapolated"]) / abs(entry["extrapolated"]) for value in entry["values"]]
        points = [(h, e) for h, e in zip(sizes, errors) if e > 0]
        if len(points) < 2:
            continue
        ax.loglog(*zip(*points), "o-", label=f"{name} (p = {entry['observed_order']:.2f})")
    ax.set_xlabel("patch size (mm)")
    ax.set_ylabel("|value - extrapolated| / |extrapolated|")
    ax.set_title(document["scene"], fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


# --- parameter sweeps -------------------------------------------------------------------------------------------

def parse_setting(text):
    """``KEY=V1,V2,...`` -> ``(key, [values])``: each value a TOML literal (number, inf, true, "text") or a bare word."""
    import tomllib

    from .errors import UsageError

    key, equals, values = text.partition("=")
    key = key.strip()
    if not equals or not key or not values.strip() or not all(part.strip() for part in key.split(".")):
        raise UsageError(f"--set must be KEY=V1,V2,... with a dotted scene key (e.g. geometry.slope=0,0.003), "
                         f"got {text!r}")
    parsed = []
    for item in values.split(","):
        item = item.strip()
        if not item:
            raise UsageError(f"--set {key}: an empty value in {values!r}")
        try:
            parsed.append(tomllib.loads(f"v = {item}")["v"])
        except tomllib.TOMLDecodeError:
            parsed.append(item)
    return key, parsed


def shown(value):
    """A parameter value as the scene file spells it (``true``, ``inf``, ``0.003``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _with(data, key, value):
    import copy

    changed = copy.deepcopy(data)
    table = changed
    *parents, leaf = key.split(".")
    for name in parents:
        table = table.setdefault(name, {})
        if not isinstance(table, dict):
            raise SceneError(key, f"{name!r} is not a table of the scene")
    table[leaf] = value
    return changed


def sweep_scenes(data, settings, base_dir, source, comm, output_directory=None):
    """Every combination of the settings as a validated scene: ``[(values, scene)]``. Collective; raises first."""
    import itertools

    from .scene import scene_from_dict

    keys = [key for key, _ in settings]
    scenes = []
    for combination in itertools.product(*(values for _, values in settings)):
        changed = data
        for key, value in zip(keys, combination):
            changed = _with(changed, key, value)
        scene = scene_from_dict(changed, base_dir=base_dir, source=source, comm=comm, output_directory=output_directory)
        scenes.append((dict(zip(keys, combination)), scene))
    return scenes


def sweep(path, settings, comm, output_directory=None, progress=None):
    """Solve the scene file at ``path`` for every combination of ``settings``. Collective.

    A run whose solve fails (it does not converge, its contact reaches the
    blanket's edge) is recorded with its error and the sweep goes on: the
    document keeps every run, ``failed`` counts the failures.  Returns
    ``(document, output directory)``.
    """
    import tomllib

    from .scene import load_scene

    scene = load_scene(path, comm=comm, output_directory=output_directory)  # the file itself is valid
    with open(path, "rb") as stream:
        data = tomllib.load(stream)
    scenes = sweep_scenes(data, settings, os.path.dirname(os.path.abspath(path)), path, comm, output_directory)
    for values, candidate in scenes:  # every combination must fit before the first solve
        check_study(candidate, [(candidate.grid.nx, candidate.grid.ny)], comm)
    if progress:
        progress(f"contactpetsc sweep: {scene.title}: {len(scenes)} runs over "
                 + ", ".join(f"{key} ({len(values)})" for key, values in settings))
    runs = []
    for k, (values, candidate) in enumerate(scenes):
        text = ", ".join(f"{key} = {shown(value)}" for key, value in values.items())
        try:
            result, elapsed = _solved(candidate, comm)
        except (ConvergenceError, BlanketTooSmallError, UnderResolvedError) as error:  # on every rank alike
            runs.append({"values": values, "error": f"{type(error).__name__}: {error}",
                         "exit_code": error.exit_code})
            if progress:
                progress(f"  run {k + 1}/{len(scenes)}: {text}: FAILED: {error}")
            continue
        runs.append({"values": values, "time": elapsed, "quantities": quantities(result.summary),
                     "underresolved": _underresolved(result)})
        if progress:
            progress(f"  run {k + 1}/{len(scenes)}: {text}: {elapsed:.2f} s, max pressure "
                     f"{result.summary.normal.max_pressure:.6g} MPa")
    failed = sum("error" in run for run in runs)
    return ({"scene": scene.title, "parameters": [key for key, _ in settings], "runs": runs, "failed": failed},
            scene.output.directory)


def write_sweep(document, directory, comm):
    """``sweep.json``, ``sweep.md`` and ``sweep.png`` in ``directory`` (rank 0). Collective; returns the paths."""
    return _write_files(document, directory, comm, "sweep", sweep_markdown, _plot_sweep, "sweep")


def _solved_runs(document):
    return [run for run in document["runs"] if "error" not in run]


def _names(document):
    runs = _solved_runs(document)
    return [name for name in runs[0]["quantities"] if all(name in run["quantities"] for run in runs)] if runs else []


def sweep_markdown(document):
    """The sweep as a Markdown table, a row a run; a failed run's row gives its error."""
    names = _names(document)
    parameters = document["parameters"]
    failures = any("error" in run for run in document["runs"])
    header = parameters + names + ["time s"] + (["failed"] if failures else [])
    lines = [f"# Sweep: {document['scene']}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for run in document["runs"]:
        cells = [shown(run["values"][key]) for key in parameters]
        if "error" in run:
            cells += ["-"] * (len(names) + 1) + [run["error"].replace("|", "/").replace("\n", " ")]
        else:
            cells += [f"{run['quantities'][name]:.6g}" for name in names] + [f"{run['time']:.2f}"]
            cells += [""] if failures else []
        lines.append("| " + " | ".join(cells) + " |")
    if failures:
        lines += ["", f"{document['failed']} of {len(document['runs'])} runs failed; their errors are above."]
    return "\n".join(lines) + "\n"


def _axis_values(values):
    """Plot positions of a parameter's values: 1/value when one is infinite (e.g. a crown radius), else the value."""
    import math

    numeric = all(isinstance(value, (int, float)) and not isinstance(value, bool) for value in values)
    if not numeric:
        return list(range(len(values))), "index"
    if any(math.isinf(value) for value in values):
        return [0.0 if math.isinf(value) else 1.0 / value for value in values], "1 / value"
    return [float(value) for value in values], ""


def _plot_sweep(document, path):
    import math

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = _names(document)
    first = document["parameters"][0]
    others = document["parameters"][1:]
    columns = min(3, max(1, len(names)))
    rows = max(1, math.ceil(len(names) / columns))
    figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.0 * rows), squeeze=False)
    groups = {}
    for run in _solved_runs(document):
        groups.setdefault(tuple(run["values"][key] for key in others), []).append(run)
    for ax, name in zip(axes.ravel(), names):
        for label, runs in groups.items():
            x, how = _axis_values([run["values"][first] for run in runs])
            ax.plot(x, [run["quantities"][name] for run in runs], "o-",
                    label=", ".join(f"{key} = {shown(value)}" for key, value in zip(others, label)) or None)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel(f"{first}" + (f" ({how})" if how else ""), fontsize=8)
        ax.tick_params(labelsize=7)
        if others:
            ax.legend(fontsize=6)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    figure.suptitle(document["scene"], fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
