#!/usr/bin/env python
"""Benchmark: the paper's Hertz case on growing grids, both operators, with the active-set method.

(The constrained CG, the default method, and the peers are in bench_solvers.py.)

For each grid (n x n patches on the paper's 10.16 mm blanket) and operator:
wall time (set-up and solve), active-set steps, KSP iterations, matvecs and
the errors against the exact Hertz solution.  The dense operator runs while
its matrix fits (``--dense-max``).  Runs under mpirun too.

    python scripts/bench_hertz.py [--sizes 32 64 128 256 512 1024] [--json FILE]
"""

import argparse
import json
import platform
import time

import harness
from mpi4py import MPI

from contactpetsc.builders import RIGID, build, hertz
from contactpetsc.solver import solve

# friction variants: none; mu = 0.5 between identical bodies (K2 = 0: the
# Cerruti operator is skipped, the cost must equal the frictionless run);
# mu = 0.5 with a rigid body 2 (K2 != 0, the paper's Fig. 4e set-up)
FRICTION = {
    "none": None,
    "mu0.5-K2=0": {"coefficient": 0.5, "compare_frictionless": False},
    "mu0.5-rigid2": {"coefficient": 0.5, "compare_frictionless": False},
}


def run_case(n, operator, linear_solver, rtol, comm, friction="none", preconditioner="fourier"):
    solver = {
        "method": "active-set",
        "operator": operator,
        "linear_solver": linear_solver,
        "preconditioner": preconditioner,
        "rtol": rtol,
    }
    extra = {"body2": RIGID} if friction == "mu0.5-rigid2" else {}
    scene = build(hertz(n, solver=solver, friction=FRICTION[friction], **extra))
    comm.Barrier()
    started = time.perf_counter()
    result = solve(scene, comm=comm)
    elapsed = time.perf_counter() - started
    summary = result.summary
    reference = summary.reference or {}
    return {
        "n": n,
        "operator": operator,
        "linear_solver": linear_solver,
        "friction": friction,
        "ranks": comm.Get_size(),
        "wall_time": elapsed,
        "setup_time": summary.solve.setup_time,
        "solve_time": summary.solve.solve_time,
        "active_set_iterations": summary.solve.active_set_iterations,
        "ksp_iterations": summary.solve.ksp_iterations,
        "ksp_iterations_per_step": summary.solve.ksp_iterations_per_step,
        "matvecs": summary.solve.matvecs,
        "error_max_pressure": reference.get("error_max_pressure", float("nan")),
        "error_approach": reference.get("error_approach", float("nan")),
        "error_contact_area": reference.get("error_contact_area", float("nan")),
        "error_pressure_l2": reference.get("error_pressure_l2", float("nan")),
        "load_error": summary.normal.load_error,
    }


def main():
    harness.require_pinned()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128, 256, 512, 1024, 2048])
    parser.add_argument(
        "--dense-max",
        type=int,
        default=128,
        help="largest n for the dense operator with GMRES (n=128: a 2.1 GB matrix)",
    )
    parser.add_argument(
        "--direct-max",
        type=int,
        default=64,
        help="largest n for the dense operator with LU (cost grows as n^6)",
    )
    parser.add_argument("--rtol", type=float, default=1e-10)
    parser.add_argument(
        "--time-limit",
        type=float,
        default=60.0,
        help="run a larger FFT grid only if its predicted time is below this (s)",
    )
    parser.add_argument(
        "--friction-max",
        type=int,
        default=256,
        help="largest n for the friction rows (FFT operator)",
    )
    parser.add_argument(
        "--preconditioner",
        choices=["fourier", "none"],
        default="fourier",
        help="GMRES preconditioner (solver.preconditioner)",
    )
    parser.add_argument("--json", help="write the rows to this JSON file")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    rows = []
    header = (
        f"{'n':>5} {'operator':>8} {'solver':>6} {'friction':>12} {'time s':>8} {'setup':>7} "
        f"{'AS':>3} {'KSP':>6} {'matvec':>6} {'err p0':>9} {'err delta':>9} {'err area':>9} "
        f"{'err L2':>9}"
    )
    if comm.Get_rank() == 0:
        print(
            f"# Hertz benchmark on {comm.Get_size()} rank(s), "
            f"{platform.processor() or platform.machine()}, preconditioner {args.preconditioner}, "
            f"rtol {args.rtol:g}"
        )
        print(header)
    cases = []
    for n in sorted(args.sizes):
        if n <= args.direct_max:
            cases.append((n, "dense", "direct", "none"))
        if n <= args.dense_max:
            cases.append((n, "dense", "gmres", "none"))
        if n <= args.friction_max:
            cases += [(n, "fft", "gmres", "mu0.5-K2=0"), (n, "fft", "gmres", "mu0.5-rigid2")]
        cases.append((n, "fft", "gmres", "none"))
    fft_times = []
    for n, operator, linear_solver, friction in cases:
        if operator == "fft" and friction == "none" and len(fft_times) >= 2:
            # extrapolate with the growth of the last doubling
            predicted = fft_times[-1] * fft_times[-1] / max(fft_times[-2], 1e-3)
            if predicted > args.time_limit:
                if comm.Get_rank() == 0:
                    print(
                        f"# n = {n} skipped: predicted {predicted:.0f} s > --time-limit "
                        f"{args.time_limit:.0f} s"
                    )
                break
        row = run_case(n, operator, linear_solver, args.rtol, comm, friction, args.preconditioner)
        rows.append(row)
        if operator == "fft" and friction == "none":
            fft_times.append(row["wall_time"])
        if comm.Get_rank() == 0:
            print(
                f"{n:5d} {operator:>8} {linear_solver:>6} {friction:>12} {row['wall_time']:8.2f} "
                f"{row['setup_time']:7.2f} {row['active_set_iterations']:3d} "
                f"{row['ksp_iterations']:6d} {row['matvecs']:6d} {row['error_max_pressure']:9.2e} "
                f"{row['error_approach']:9.2e} {row['error_contact_area']:9.2e} "
                f"{row['error_pressure_l2']:9.2e}  KSP/step {row['ksp_iterations_per_step']}",
                flush=True,
            )
    if comm.Get_rank() == 0 and args.json:
        with open(args.json, "w") as stream:
            json.dump(
                {"machine": platform.uname()._asdict(), "rtol": args.rtol, "rows": rows},
                stream,
                indent=2,
            )


if __name__ == "__main__":
    main()
