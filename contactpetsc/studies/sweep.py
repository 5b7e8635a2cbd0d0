"""``contactpetsc sweep``: one scene solved over a grid of parameter values
(``--set KEY=V1,V2,...``).

Every combination is validated as a scene before any solve; each is then a
normal solve (a failed one is recorded and the others go on).  A sweep over
steady rolling's ``rolling.*`` keys alone (a creep curve) solves the normal
problem once: each later run rolls at the first run's pressure.  A sweep over
``load.normal_force`` alone (a load curve) starts each run's constrained CG from
the previous run's pressure scaled to its load where the plan allows
(:func:`contactpetsc.solver.pipeline.warm_pressure`).  Collective;
rank 0 writes ``sweep.json``, ``sweep.md`` and ``sweep.png``.
"""

import os

from ..convergence import quantities
from ..errors import BlanketTooSmallError, ConvergenceError, SceneError, UnderResolvedError
from .converge import check_study, solved, underresolved
from .files import write_files


def parse_setting(text):
    """``KEY=V1,V2,...`` -> ``(key, [values])``: each value a TOML literal (number, inf, true,
    "text", an array ``[1e-4, 0]``: the commas inside brackets or quotes are its own) or a bare
    word."""
    import tomllib

    from ..errors import UsageError

    key, equals, values = text.partition("=")
    key = key.strip()
    if (
        not equals
        or not key
        or not values.strip()
        or not all(part.strip() for part in key.split("."))
    ):
        raise UsageError(
            "--set must be KEY=V1,V2,... with a dotted scene key (e.g. geometry.slope=0,0.003), "
            f"got {text!r}"
        )
    parsed = []
    for item in _top_level_items(values):
        item = item.strip()
        if not item:
            raise UsageError(f"--set {key}: an empty value in {values!r}")
        try:
            parsed.append(tomllib.loads(f"v = {item}")["v"])
        except tomllib.TOMLDecodeError:
            parsed.append(item)
    return key, parsed


def _top_level_items(values):
    """``values`` split at the commas outside brackets and quotes."""
    items, depth, quote, start = [], 0, None, 0
    for k, character in enumerate(values):
        if quote:
            quote = None if character == quote else quote
        elif character in "\"'":
            quote = character
        elif character == "[":
            depth += 1
        elif character == "]":
            depth -= 1
        elif character == "," and depth == 0:
            items.append(values[start:k])
            start = k + 1
    return items + [values[start:]]


def shown(value):
    """A parameter value as the scene file spells it (``true``, ``inf``, ``0.003``,
    ``[0.0001, 0]``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(shown(item) for item in value) + "]"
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
    """Every combination of the settings as a validated scene: ``[(values, scene)]``. Collective;
    raises first."""
    import itertools

    from ..scene import scene_from_dict

    keys = [key for key, _ in settings]
    scenes = []
    for combination in itertools.product(*(values for _, values in settings)):
        changed = data
        for key, value in zip(keys, combination, strict=True):
            changed = _with(changed, key, value)
        scene = scene_from_dict(
            changed, base_dir=base_dir, source=source, comm=comm, output_directory=output_directory
        )
        scenes.append((dict(zip(keys, combination, strict=True)), scene))
    return scenes


def sweep(path, settings, comm, output_directory=None, progress=None):
    """Solve the scene file at ``path`` for every combination of ``settings``. Collective.

    A run whose solve fails (it does not converge, its contact reaches the
    blanket's edge) is recorded with its error and the sweep goes on: the
    document keeps every run, ``failed`` counts the failures.  Returns
    ``(document, output directory)``.
    """
    import tomllib

    from ..scene import load_scene

    # the file itself is valid
    scene = load_scene(path, comm=comm, output_directory=output_directory)
    with open(path, "rb") as stream:
        data = tomllib.load(stream)
    scenes = sweep_scenes(
        data, settings, os.path.dirname(os.path.abspath(path)), path, comm, output_directory
    )
    for _, candidate in scenes:  # every combination must fit before the first solve
        check_study(candidate, [(candidate.grid.nx, candidate.grid.ny)], comm)
    if progress:
        progress(
            f"contactpetsc sweep: {scene.title}: {len(scenes)} runs over "
            + ", ".join(f"{key} ({len(values)})" for key, values in settings)
        )
    warm = scene.friction.rolling and all(key.startswith("rolling.") for key, _ in settings)
    # a load curve: each load from the previous one's pressure, scaled (solver.warm_pressure)
    loads = [key for key, _ in settings] == ["load.normal_force"] and not scene.friction.rolling
    runs, start = [], None
    for k, (values, candidate) in enumerate(scenes):
        run, result = _run(k, values, candidate, len(scenes), comm, progress, start)
        runs.append(run)
        if loads:
            start = result  # None after a failed run: the next one starts afresh
        else:
            start = start or (result if warm else None)
    failed = sum("error" in run for run in runs)
    return (
        {
            "scene": scene.title,
            "parameters": [key for key, _ in settings],
            "normal_solved_once": bool(warm),
            "warm_started": bool(warm or loads),
            "runs": runs,
            "failed": failed,
        },
        scene.output.directory,
    )


def _run(k, values, candidate, count, comm, progress, start=None):
    """Solve run ``k`` of ``count`` (from ``start``, a warm start, when given): its entry of the
    document, with the error of a failed solve, and its result (None when it failed).
    Collective."""
    text = ", ".join(f"{key} = {shown(value)}" for key, value in values.items())
    try:
        result, elapsed = solved(candidate, comm, start)
    # on every rank alike
    except (ConvergenceError, BlanketTooSmallError, UnderResolvedError) as error:
        if progress:
            progress(f"  run {k + 1}/{count}: {text}: FAILED: {error}")
        return {
            "values": values,
            "error": f"{type(error).__name__}: {error}",
            "exit_code": error.exit_code,
        }, None
    if progress:
        progress(
            f"  run {k + 1}/{count}: {text}: {elapsed:.2f} s, max pressure "
            f"{result.summary.normal.max_pressure:.6g} MPa"
        )
    entry = {
        "values": values,
        "time": elapsed,
        "quantities": quantities(result.summary),
        "underresolved": underresolved(result),
        # how the normal solve started: nested, uniform, or warm (from the previous load)
        "start": result.summary.solve.start,
    }
    rolling = result.summary.rolling
    if rolling is not None:
        # the creep curve's references: saturation, and whether the run is in full adhesion
        # (Kalker's linear theory: the force proportional to the creepage)
        entry["saturation_force"] = rolling.coefficient * result.summary.normal.total_load
        entry["full_adhesion"] = rolling.creep_coefficients is not None
    return entry, result


def write_sweep(document, directory, comm):
    """``sweep.json``, ``sweep.md`` and ``sweep.png`` in ``directory`` (rank 0). Collective; returns
    the paths."""
    return write_files(document, directory, comm, "sweep", sweep_markdown, _plot_sweep, "sweep")


def _solved_runs(document):
    return [run for run in document["runs"] if "error" not in run]


def _names(document):
    runs = _solved_runs(document)
    return (
        [name for name in runs[0]["quantities"] if all(name in run["quantities"] for run in runs)]
        if runs
        else []
    )


def sweep_markdown(document):
    """The sweep as a Markdown table, a row a run; a failed run's row gives its error."""
    names = _names(document)
    parameters = document["parameters"]
    failures = any("error" in run for run in document["runs"])
    header = parameters + names + ["time s"] + (["failed"] if failures else [])
    lines = [
        f"# Sweep: {document['scene']}",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for run in document["runs"]:
        cells = [shown(run["values"][key]) for key in parameters]
        if "error" in run:
            cells += ["-"] * (len(names) + 1) + [run["error"].replace("|", "/").replace("\n", " ")]
        else:
            cells += [f"{run['quantities'][name]:.6g}" for name in names] + [f"{run['time']:.2f}"]
            cells += [""] if failures else []
        lines.append("| " + " | ".join(cells) + " |")
    if failures:
        lines += [
            "",
            f"{document['failed']} of {len(document['runs'])} runs failed; their errors are above.",
        ]
    return "\n".join(lines) + "\n"


def _axis_values(values):
    """Plot positions of a parameter's values: 1/value when one is infinite (e.g. a crown radius),
    else the value."""
    import math

    if values and all(isinstance(value, list) and value for value in values):
        return _vector_axis(values)
    numeric = all(
        isinstance(value, (int, float)) and not isinstance(value, bool) for value in values
    )
    if not numeric:
        return list(range(len(values))), "index"
    if any(math.isinf(value) for value in values):
        return [0.0 if math.isinf(value) else 1.0 / value for value in values], "1 / value"
    return [float(value) for value in values], ""


def _vector_axis(values):
    """Plot positions of vector values (``rolling.creepage = [xi, eta]``): the first component
    that varies, or the index."""
    if len({len(value) for value in values}) == 1:
        for k in range(len(values[0])):
            column = [value[k] for value in values]
            if len(set(column)) > 1 and all(
                isinstance(item, (int, float)) and not isinstance(item, bool) for item in column
            ):
                return [float(item) for item in column], f"component {k}"
    return list(range(len(values))), "index"


def _creep_curve_references(ax, document, first, name):
    """On a creep force against a creepage: saturation at +-mu Fn (dashed) and linear theory,
    the line through the origin and the smallest run in full adhesion (dotted)."""
    runs = _solved_runs(document)
    if first != "rolling.creepage" or not name.startswith("rolling_force_") or not runs:
        return
    x, how = _axis_values([run["values"][first] for run in runs])
    if how not in ("component 0", "component 1") or name[-1] != "xy"[int(how[-1])]:
        return
    saturation = runs[0]["saturation_force"]
    for level in (saturation, -saturation):
        ax.axhline(level, color="grey", linestyle="--", linewidth=0.8)
    adhering = [(abs(p), p, run) for p, run in zip(x, runs, strict=True) if run["full_adhesion"]]
    if adhering and min(adhering)[1] != 0.0:
        _, position, run = min(adhering, key=lambda item: item[0])
        slope = run["quantities"][name] / position
        reach = saturation / abs(slope)
        ends = [max(min(min(x), 0.0), -reach), min(max(max(x), 0.0), reach)]
        ax.plot(ends, [slope * end for end in ends], ":", color="grey", linewidth=0.8)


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
    for ax, name in zip(axes.ravel()[: len(names)], names, strict=True):
        for label, runs in groups.items():
            x, how = _axis_values([run["values"][first] for run in runs])
            ax.plot(
                x,
                [run["quantities"][name] for run in runs],
                "o-",
                label=", ".join(
                    f"{key} = {shown(value)}" for key, value in zip(others, label, strict=True)
                )
                or None,
            )
        _creep_curve_references(ax, document, first, name)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel(f"{first}" + (f" ({how})" if how else ""), fontsize=8)
        ax.tick_params(labelsize=7)
        if others:
            ax.legend(fontsize=6)
    for ax in axes.ravel()[len(names) :]:
        ax.set_visible(False)
    figure.suptitle(document["scene"], fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
