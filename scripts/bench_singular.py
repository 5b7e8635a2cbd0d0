#!/usr/bin/env python
"""Benchmark: the aligned roller with singular edge elements against constant ones on the same grid.

    python scripts/bench_singular.py [--grids 64x512 128x2048] [--repeat 3] [--markdown FILE]

The paper's rigid roller (R 50.8 mm, length 12.7 mm, 26.7 kN, steel; a 3.2 mm
wide blanket), FFT operator, summary only: set-up + solve time (median of
``--repeat``) and peak resident memory, each case in its own process with one
BLAS thread.  Targets (issue 11): <= 3 s at 64 x 512 and <= 30 s at
128 x 2048 on one rank, peak memory <= 2 x the constant-element run.
"""

import argparse
import json
import os
import resource
import statistics
import sys
import time

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def case(nx, ny, edges):
    from mpi4py import MPI

    from contactpetsc.builders import build, roller
    from contactpetsc.solver import solve

    scene = build(roller(nx, ny, size_x=3.2, edge_elements=edges, solver={"operator": "fft"}))
    started = time.perf_counter()
    result = solve(scene, comm=MPI.COMM_SELF)
    elapsed = time.perf_counter() - started
    summary = result.summary
    intensity = summary.stress_intensity
    print(
        json.dumps(
            {
                "nx": nx,
                "ny": ny,
                "edges": edges,
                "time": elapsed,
                "setup": summary.solve.setup_time,
                "method": summary.solve.method,
                "iterations": summary.solve.iterations,
                "ksp_iterations": summary.solve.ksp_iterations,
                "matvecs": summary.solve.matvecs,
                "max_k": intensity.max_lower if intensity is not None else None,
                "operator": summary.solve.operator,
                "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            }
        )
    )


def run(nx, ny, edges):
    return harness.case_process(__file__, nx, ny, edges)


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--case", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--grids", nargs="+", default=["64x512", "128x2048"])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--markdown")
    args = parser.parse_args()
    if args.case:
        return case(int(args.case[0]), int(args.case[1]), args.case[2])
    lines = [
        "| nx x ny | edge elements | operator | set-up + solve s (median) | set-up s | runs | "
        "method, steps, KSP | products | K max (MPa mm^0.5) | peak MB | memory ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for grid in args.grids:
        nx, ny = (int(v) for v in grid.split("x"))
        base = None
        for edges in ("constant", "singular"):
            rows = [run(nx, ny, edges) for _ in range(args.repeat)]
            row, times = rows[0], [r["time"] for r in rows]
            memory = max(r["peak_memory_mb"] for r in rows)
            base = base or memory
            lines.append(
                f"| {nx} x {ny} | {edges} | {row['operator']} | {statistics.median(times):.2f} | "
                f"{row['setup']:.2f} | {', '.join(f'{t:.2f}' for t in times)} | {row['method']}, "
                f"{row['iterations']}, {row['ksp_iterations']} | {row['matvecs']} | "
                f"{'' if row['max_k'] is None else format(row['max_k'], '.2f')} | {memory:.0f} | "
                f"{memory / base:.2f} |"
            )
            print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.markdown:
        with open(args.markdown, "w") as stream:
            stream.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
