"""How the subsurface stresses near a roller's sharp end converge (issue 13, singular edge
elements).

With singular edge elements the pressure is p' times the square-root weight at the patch centres,
and the volume takes it piecewise constant at those values: near the end the singularity is cut off
at the first patch. This measures what that costs: the von Mises stress at fixed points below the
loaded end of the tilted roller of Fig. 10 (x = 0, y = -l + d, depth z), interpolated linearly in y
between patch centres, for patches_y = 64 .. 512 (patches_x = 64 over 4 mm), with the differences
between successive grids.

    python scripts/subsurface_edge_study.py [--markdown docs/subsurface_edge.md]
"""

import argparse
import os

import harness
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

DISTANCES = (0.05, 0.1, 0.25, 0.5, 1.0)  # mm from the end along the axis
DEPTHS = (0.02, 0.05, 0.1, 0.2, 0.5)  # mm
CENTRE_VALUES = (
    False  # --centre-values: the pressure at the patch centres instead of the patch means
)


def values(ny):
    from mpi4py import MPI

    from contactpetsc.builders import build, roller
    from contactpetsc.solver import solve
    from contactpetsc.subsurface import surface_pressure
    from contactpetsc.subsurface.derived import von_mises
    from contactpetsc.subsurface.volume import StressLayers

    scene = build(
        roller(
            64, ny, size_x=4.0, edge_elements="singular", slope=0.003, solver={"operator": "fft"}
        )
    )
    result = solve(scene, comm=MPI.COMM_SELF)
    grid = scene.grid
    pressure = result.fields["pressure"] if CENTRE_VALUES else surface_pressure(result)
    layers = StressLayers(grid, MPI.COMM_SELF, scene.body2.poisson_ratio, pressure)
    row = int(np.argmin(np.abs(grid.x)))
    end = -0.5 * scene.geometry.length
    table = np.empty((len(DEPTHS), len(DISTANCES)))
    for k, z in enumerate(DEPTHS):
        line = von_mises(layers(z))[row]
        table[k] = np.interp(end + np.array(DISTANCES), grid.y, line)
    return table


def main():
    harness.require_pinned()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--ny", type=int, nargs="+", default=[64, 128, 256, 512])
    parser.add_argument("--markdown")
    parser.add_argument(
        "--centre-values",
        action="store_true",
        help="load the volume with the centre values p' w(y_centre) instead of the patch means",
    )
    args = parser.parse_args()
    global CENTRE_VALUES
    CENTRE_VALUES = args.centre_values
    tables = {ny: values(ny) for ny in args.ny}
    load = (
        "the centre values p' w(y_c)"
        if CENTRE_VALUES
        else "each patch's mean pressure (the volume's default)"
    )
    lines = [
        "von Mises (MPa) at x = 0 below the loaded end y = -l of the Fig. 10 roller (slope 0.003, "
        f"singular edge elements, patches_x = 64 over 4 mm), loaded with {load}; in brackets the "
        "change from the previous patches_y.",
        "",
    ]
    header = "| depth z (mm) | y + l (mm) | " + " | ".join(f"ny = {ny}" for ny in args.ny) + " |"
    lines += [header, "|" + "---|" * (2 + len(args.ny))]
    for k, z in enumerate(DEPTHS):
        for j, d in enumerate(DISTANCES):
            cells, previous = [], None
            for ny in args.ny:
                value = tables[ny][k, j]
                cells.append(
                    f"{value:.1f}"
                    + ("" if previous is None else f" ({(value - previous) / value:+.1%})")
                )
                previous = value
            lines.append(f"| {z:g} | {d:g} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    if args.markdown:
        with open(args.markdown, "w") as handle:
            handle.write(text)
    print(text)


if __name__ == "__main__":
    main()
