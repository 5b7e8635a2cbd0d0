#!/usr/bin/env python
"""Benchmark: sliding with coupled friction against the frictionless solve of the same grid.

    python scripts/bench_friction.py [--sizes 256 512 1024 2048] [--repeat 3] [--json FILE] [--plot
    FILE]

The paper's Hertz case (FFT operator, summary only) on n x n patches, body 2
rigid so that K2 != 0 (as configs/hertz_friction.toml), mu = 0.5, no
frictionless comparison solve; against the same scene without friction.  Each
case runs in its own process (its peak resident memory is the process's
maximum), one after the other on one rank with one BLAS thread
(OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 are set for the child processes);
the time is the median of ``--repeat`` runs, the ratio friction/frictionless
is taken between medians of the same run.  With ``--active-set`` the active
set (the previous method for friction) runs too, up to ``--active-set-max``.
"""

import argparse
import json
import os
import platform
import resource
import statistics
import sys
import time
from itertools import pairwise

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def case(n, kind):
    """One solve in this process; prints one JSON line."""
    from mpi4py import MPI

    from contactpetsc.builders import RIGID, build, hertz
    from contactpetsc.solver import solve

    friction = (
        None if kind == "frictionless" else {"coefficient": 0.5, "compare_frictionless": False}
    )
    method = {"frictionless": "auto", "fixed-point": "fixed-point", "active-set": "active-set"}[
        kind
    ]
    scene = build(
        hertz(
            n,
            body2=RIGID,
            friction=friction,
            solver={"operator": "fft", "method": method, "rtol": 1e-10, "gap_tolerance": 1e-9},
        )
    )
    started = time.perf_counter()
    result = solve(scene, comm=MPI.COMM_SELF)
    elapsed = time.perf_counter() - started
    summary = result.summary
    steps = result.steps
    inner = summary.solve.inner_iterations if kind == "fixed-point" else None
    row = {
        "n": n,
        "kind": kind,
        "method": summary.solve.method,
        "time": elapsed,
        "setup": summary.solve.setup_time,
        "iterations": summary.solve.iterations,
        "inner_iterations": inner,
        "ksp_iterations": summary.solve.ksp_iterations,
        "matvecs": summary.solve.matvecs,
        "preconditioner_applications": summary.solve.preconditioner_applications,
        "coarse_iterations": summary.solve.coarse_iterations,
        "outer_residuals": [step.residual for step in steps] if kind == "fixed-point" else None,
        "max_pressure": summary.normal.max_pressure,
        "approach": summary.normal.approach,
        "load_error": summary.normal.load_error,
        "penetration": summary.residuals.relative_penetration,
        "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    print(json.dumps(row), flush=True)


def run(n, kind):
    return harness.case_process(__file__, n, kind)


def contraction(residuals):
    """Median ratio of successive outer residuals (the measured contraction)."""
    ratios = [b / a for a, b in pairwise(residuals) if a > 0]
    return statistics.median(ratios) if ratios else None


def table(rows):
    lines = [
        "| n | solve | method | time s (median) | ratio | iterations | inner CG | products | "
        "precond. | contraction | peak MB | memory ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n in sorted({row["n"] for row in rows}):
        base = next(row for row in rows if row["n"] == n and row["kind"] == "frictionless")
        for row in (row for row in rows if row["n"] == n):
            rate = contraction(row["outer_residuals"]) if row["outer_residuals"] else None
            lines.append(
                f"| {n} | {row['kind']} | {row['method']} | {row['time']:.2f} | "
                f"{row['time'] / base['time']:.2f} | {row['iterations']} | "
                f"{row['inner_iterations'] if row['inner_iterations'] is not None else ''} | "
                f"{row['matvecs']} | {row['preconditioner_applications']} | "
                f"{'' if rate is None else f'{rate:.3f}'} | {row['peak_memory_mb']:.0f} | "
                f"{row['peak_memory_mb'] / base['peak_memory_mb']:.2f} |"
            )
    return "\n".join(lines)


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for kind in ("frictionless", "fixed-point", "active-set"):
        points = sorted((row["n"], row["time"]) for row in rows if row["kind"] == kind)
        if points:
            ax.loglog(*zip(*points, strict=True), "o-", label=kind)
    ax.set_xlabel("n (n x n patches)")
    ax.set_ylabel("time (s), median")
    ax.set_title("Hertz, mu = 0.5, rigid body 2: friction against frictionless")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--case", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024, 2048])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--active-set", action="store_true", help="also the active set (the old friction method)"
    )
    parser.add_argument("--active-set-max", type=int, default=512)
    parser.add_argument("--json")
    parser.add_argument("--plot")
    args = parser.parse_args()
    if args.case:
        return case(int(args.case[0]), args.case[1])
    print(
        f"# {platform.node()} {platform.processor()} python {platform.python_version()}; one rank, "
        f"one thread; median of {args.repeat}",
        flush=True,
    )
    rows = []
    for n in args.sizes:
        kinds = ["frictionless", "fixed-point"] + (
            ["active-set"] if args.active_set and n <= args.active_set_max else []
        )
        for kind in kinds:
            repeats = [run(n, kind) for _ in range(args.repeat if kind != "active-set" else 1)]
            row = repeats[0]
            row["times"] = [r["time"] for r in repeats]
            row["time"] = statistics.median(row["times"])
            row["peak_memory_mb"] = max(r["peak_memory_mb"] for r in repeats)
            rows.append(row)
            print(
                f"# {n} {kind}: {row['time']:.2f} s (runs "
                f"{', '.join(f'{t:.2f}' for t in row['times'])}), {row['iterations']} iterations, "
                f"inner {row['inner_iterations']}, {row['matvecs']} products, "
                f"{row['peak_memory_mb']:.0f} MB",
                flush=True,
            )
    print(table(rows))
    if args.json:
        with open(args.json, "w") as stream:
            json.dump({"machine": platform.node(), "rows": rows}, stream, indent=1)
    if args.plot:
        plot(rows, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
