#!/usr/bin/env python
"""Benchmark: one steady rolling solve against the frictionless solve of the same scene (issue 27,
acceptance 4).

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/bench_rolling.py \
        [--sizes 256 512 1024 2048] [--repeats 3] [--markdown docs/bench_rolling.md] [--json F]

The paper's Hertz case (two steel bodies: K2 = 0; FFT operator, summary only) on n x n patches,
frictionless, and with friction.regime = "rolling", mu = 0.3 and a longitudinal creepage at half
of saturation's by Kalker's linear theory (xi = mu Fn / (2 G c^2 C11), C11 of a/b = 0.63 at
nu = 0.3: about 4.0): stick at the leading edge, slip behind.  On the --sweep-sizes grids also
the 20-point creep curve as a sweep over rolling.creepage solves it (the normal problem once,
creepages from 0.2 to 4 times the half-saturation one), against the one rolling solve.  Each run
is a process of its own (its peak resident memory by GNU time); the times are the solve's own
(``solve()``), medians of the repeats, the frictionless and the rolling runs interleaved (a slow
phase of a shared machine falls on both); the ratios are taken between the medians of the same
run.
"""

import json
import math
import os
import sys
import time

import harness

HERTZ_FORCE = 88960.0
MU = 0.3
# the creep curve's points (issue 27: a 20-point curve by sweep, at most 20 times one solve)
SWEEP_POINTS = 20


def creepage():
    """Half of saturation's creepage by linear theory for the paper's Hertz case."""
    from contactpetsc.builders import build, hertz
    from contactpetsc.materials import combined_shear_modulus, contact_modulus
    from contactpetsc.reference import hertz_elliptic

    scene = build(hertz(64))
    geometry = scene.geometry
    exact = hertz_elliptic(
        geometry.curvature_x,
        geometry.curvature_y,
        HERTZ_FORCE,
        contact_modulus(scene.body1, scene.body2),
    )
    c2 = exact.semi_axis_x * exact.semi_axis_y
    return 0.5 * MU * HERTZ_FORCE / (combined_shear_modulus(scene.body1, scene.body2) * c2 * 4.0)


def case(n, kind):
    """One solve in this process; prints one JSON line."""
    from mpi4py import MPI

    from contactpetsc.builders import build, hertz
    from contactpetsc.solver import solve

    data = hertz(
        n,
        solver={"operator": "fft", "method": "cg"},
        output={"formats": ["summary"]},
        friction={"coefficient": MU, "regime": "rolling"} if kind == "rolling" else None,
    )
    if kind == "rolling":
        data["rolling"] = {"creepage": [creepage(), 0.0]}
    scene = build(data)
    started = time.perf_counter()
    result = solve(scene, comm=MPI.COMM_SELF)
    elapsed = time.perf_counter() - started
    summary = result.summary
    rolling = summary.rolling
    row = {
        "n": n,
        "kind": kind,
        "time": elapsed,
        "normal_iterations": summary.solve.iterations,
        "newton_steps": rolling.iterations if rolling else None,
        "coarse_steps": rolling.coarse_iterations if rolling else None,
        "gmres_iterations": rolling.linear_iterations if rolling else None,
        "products": rolling.products if rolling else None,
        "rolling_time": rolling.time if rolling else None,
        "force_ratio": math.hypot(*rolling.force) / (MU * HERTZ_FORCE) if rolling else None,
        "stick_patches": rolling.stick_patches if rolling else None,
    }
    print(json.dumps(row), flush=True)


def sweep_case(n, points):
    """The creep curve as ``contactpetsc sweep --set rolling.creepage=...`` solves it: ``points``
    creepages from a fifth of half saturation's to twice saturation's by linear theory, the
    normal problem solved once (each run from the first result: ``solve(start=)``, the sweep's
    warm start); prints one JSON line with the whole curve's time."""
    from mpi4py import MPI

    from contactpetsc.builders import build, hertz
    from contactpetsc.solver import solve

    half = creepage()
    first, forces, steps = None, [], []
    started = time.perf_counter()
    for k in range(1, points + 1):
        data = hertz(
            n,
            solver={"operator": "fft", "method": "cg"},
            output={"formats": ["summary"]},
            friction={"coefficient": MU, "regime": "rolling"},
        )
        data["rolling"] = {"creepage": [4.0 * half * k / points, 0.0]}
        result = solve(build(data), comm=MPI.COMM_SELF, start=first)
        first = first or result
        forces.append(result.summary.rolling.force[0] / (MU * HERTZ_FORCE))
        steps.append(result.summary.rolling.iterations)
    elapsed = time.perf_counter() - started
    row = {"n": n, "kind": "sweep", "time": elapsed, "points": points}
    row.update(force_ratios=forces, newton_steps=steps)
    print(json.dumps(row), flush=True)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--case":
        if sys.argv[3] == "sweep":
            sweep_case(int(sys.argv[2]), SWEEP_POINTS)
        else:
            case(int(sys.argv[2]), sys.argv[3])
        return
    parser = harness.parser(__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024])
    parser.add_argument(
        "--sweep-sizes",
        type=int,
        nargs="*",
        default=[256],
        help=f"grids of the {SWEEP_POINTS}-point creep curve against one rolling solve",
    )
    args = parser.parse_args()
    harness.require_pinned()
    records, rows = [], []
    for n in args.sizes:
        kinds = ["frictionless", "rolling"] + (["sweep"] if n in args.sweep_sizes else [])
        measured = harness.json_cases(
            os.path.abspath(__file__), [(n, kind) for kind in kinds], args.repeats
        )
        plain, rolling = measured[:2]
        records += [plain, rolling]
        curve = None
        if n in args.sweep_sizes:
            curve = measured[2]
            curve["ratio_to_one_solve"] = curve["time"] / rolling["time"]
            records.append(curve)
            print(f"{n}: creep curve {curve['time']:.2f} s", flush=True)
        rows.append(
            (
                f"{n}^2",
                f"{plain['time']:.2f}",
                plain["normal_iterations"],
                f"{rolling['time']:.2f}",
                f"{rolling['rolling_time']:.2f}",
                f"{rolling['newton_steps']} ({rolling['coarse_steps']})",
                rolling["gmres_iterations"],
                rolling["products"],
                f"{rolling['force_ratio']:.3f}",
                f"{rolling['time'] / plain['time']:.1f}",
                f"{plain['peak_mb']:.0f}",
                f"{rolling['peak_mb']:.0f}",
                f"{rolling['peak_mb'] / plain['peak_mb']:.2f}",
                "-"
                if curve is None
                else f"{curve['time']:.2f} ({curve['ratio_to_one_solve']:.1f}x)",
            )
        )
        print(
            f"{n}: frictionless {plain['time']:.2f} s, rolling {rolling['time']:.2f} s", flush=True
        )
    harness.write(
        args,
        "Steady rolling: one rolling solve against the frictionless solve",
        __doc__.split("\n\n", 2)[2].strip(),
        [
            "grid",
            "frictionless s",
            "CG iterations",
            "rolling s",
            "of it rolling s",
            "Newton steps (coarse)",
            "GMRES iterations",
            "products",
            "|F| / mu Fn",
            "time ratio",
            "frictionless MB",
            "rolling MB",
            "memory ratio",
            f"{SWEEP_POINTS}-point creep curve s (/ rolling s)",
        ],
        rows,
        records,
    )


if __name__ == "__main__":
    main()
