"""Refinement study of the sharp-edge treatments on the paper's aligned roller.

    python scripts/edge_study.py [--quick] [--out docs/edge_study.md]

Prints and writes (markdown) three tables for the rigid roller of Figs. 5-6
(R = 50.8 mm, length 12.7 mm, P = 26.7 kN, steel half-space):

1. the stress intensity factor at the middle of the end, under refinement
   with singular edge elements;
2. singular elements against cosine-graded constant patches: the line load
   away from the ends and the approach;
3. the critical slope of the tilted roller on refined grids.
"""

import argparse
import dataclasses
import os
import sys
import time

import harness
import numpy as np
from mpi4py import MPI

from contactpetsc.builders import build, roller
from contactpetsc.influence.singular import EdgeWeight
from contactpetsc.scene import Analysis
from contactpetsc.solver import solve

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

COMM = MPI.COMM_WORLD


def roller_scene(
    nx, ny, size_x=3.2, edge_elements="constant", spacing_y="uniform", operator="auto"
):
    """The paper's rigid roller (R 50.8 mm, length 12.7 mm, 26.7 kN) on steel."""
    return build(
        roller(
            nx,
            ny,
            size_x,
            edge_elements=edge_elements,
            spacing_y=spacing_y,
            solver={"operator": operator},
        )
    )


def say(text=""):
    if COMM.Get_rank() == 0:
        print(text, flush=True)


def line_load(result):
    grid = result.grid
    if result.scene.singular_edges:
        loads = (
            result.allgather("pressure_coefficient")
            * grid.patch_size_x
            * EdgeWeight(0.5 * grid.size_y, grid.y_edges).integrals()[None, :]
        )
    else:
        loads = result.allgather("pressure") * grid.areas()
    return grid.y, loads.sum(axis=0) / grid.sides_y


def intensity_table(grids):
    rows = [
        "| nx x ny | K at x = 0 (MPa mm^0.5) | change from the row above | p' at the centre (MPa) "
        "| approach (mm) | time (s) |",
        "|---|---|---|---|---|---|",
    ]
    previous = None
    for nx, ny in grids:
        started = time.perf_counter()
        result = solve(roller_scene(nx, ny, edge_elements="singular", operator="fft"), comm=COMM)
        elapsed = time.perf_counter() - started
        intensity = result.summary.stress_intensity
        middle = int(np.argmin(np.abs(np.asarray(intensity.x))))
        value = intensity.upper[middle]
        centre = result.allgather("pressure_coefficient")[middle, result.grid.ny // 2]
        change = "" if previous is None else f"{value - previous:+.1f}"
        rows.append(
            f"| {nx} x {ny} | {value:.1f} | {change} | {centre:.1f} | {result.approach:.6f} | "
            f"{elapsed:.1f} |"
        )
        say(rows[-1])
        previous = value
    return rows


def treatment_table(grids):
    rows = [
        "| nx x ny | max line-load difference, abs(y) < 0.8 l | approach, singular (mm) | "
        "approach, graded (mm) |",
        "|---|---|---|---|",
    ]
    for nx, ny in grids:
        singular = solve(roller_scene(nx, ny, edge_elements="singular"), comm=COMM)
        graded = solve(roller_scene(nx, ny, spacing_y="cosine"), comm=COMM)
        y, q = line_load(singular)
        y_graded, q_graded = line_load(graded)
        inner = np.abs(y) < 0.8 * 6.35
        difference = np.max(np.abs(np.interp(y[inner], y_graded, q_graded) / q[inner] - 1.0))
        rows.append(
            f"| {nx} x {ny} | {difference:.2%} | {singular.approach:.6f} | {graded.approach:.6f} |"
        )
        say(rows[-1])
    return rows


def slope_table(grids):
    rows = [
        "| nx x ny | edge elements | critical slope | bracket | solves | time (s) |",
        "|---|---|---|---|---|---|",
    ]
    for nx, ny, kind in grids:
        scene = roller_scene(
            nx, ny, size_x=4.0, edge_elements=kind, operator="fft" if kind == "singular" else "auto"
        )
        scene = dataclasses.replace(scene, analysis=Analysis(True, 1e-3))
        started = time.perf_counter()
        study = solve(scene, comm=COMM).summary.critical_slope
        elapsed = time.perf_counter() - started
        rows.append(
            f"| {nx} x {ny} | {kind} | {study.value:.6f} | {study.bracket[0]:.6f} .. "
            f"{study.bracket[1]:.6f} | {len(study.trials)} | {elapsed:.1f} |"
        )
        say(rows[-1])
    return rows


def main(argv=None):
    harness.require_pinned()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="coarse grids only (a minute)")
    parser.add_argument("--out", default=os.path.join(ROOT, "docs", "edge_study.md"))
    args = parser.parse_args(argv)
    if args.quick:
        sif, treat, slope = [(32, 32), (32, 64)], [(32, 16), (32, 32)], [(24, 32, "singular")]
    else:
        sif = [(32, 32), (48, 64), (64, 128), (64, 256), (64, 512), (128, 256)]
        treat = [(32, 16), (32, 32), (64, 64)]
        slope = [
            (24, 32, "singular"),
            (40, 64, "singular"),
            (64, 128, "singular"),
            (24, 32, "constant"),
            (40, 64, "constant"),
        ]
    sections = []
    say("stress intensity factor under refinement")
    sections.append(
        (
            "Stress intensity factor at the middle of the end, singular elements",
            intensity_table(sif),
        )
    )
    say("singular elements against graded patches")
    sections.append(("Singular elements against cosine-graded patches", treatment_table(treat)))
    say("critical slope")
    sections.append(("Critical slope of the tilted roller", slope_table(slope)))
    if COMM.Get_rank() == 0:
        with open(args.out, "w") as stream:
            stream.write(
                "# Sharp edges: refinement study (generated by `scripts/edge_study.py`)\n\n"
            )
            stream.write(
                "The paper's aligned rigid roller: R = 50.8 mm, length 12.7 mm, P = 26.7 kN, "
                "steel half-space (E = 2.099e5 MPa, nu = 0.3), blanket 3.2 mm across (4.0 mm "
                f"tilted), one process, {'quick' if args.quick else 'full'} run.\n"
            )
            for title, rows in sections:
                stream.write(f"\n## {title}\n\n" + "\n".join(rows) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
