#!/usr/bin/env python
"""Benchmark: the paper's Hertz case on growing grids, both operators.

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

import numpy as np
from mpi4py import MPI

from contactpetsc.scene import scene_from_text
from contactpetsc.solver import solve

SCENE = """
title = "Hertz {n}"
[geometry]
type = "quadratic"
radius_x = 50.8
radius_y = 101.6
[materials.body1]
young_modulus = 2.099e5
poisson_ratio = 0.3
[materials.body2]
young_modulus = 2.099e5
poisson_ratio = 0.3
[load]
normal_force = 88960.0
[blanket]
size_x = 10.16
size_y = 10.16
patches_x = {n}
patches_y = {n}
[solver]
operator = "{operator}"
linear_solver = "{linear_solver}"
rtol = {rtol}
"""


def run_case(n, operator, linear_solver, rtol, comm):
    scene = scene_from_text(SCENE.format(n=n, operator=operator, linear_solver=linear_solver, rtol=rtol))
    comm.Barrier()
    started = time.perf_counter()
    result = solve(scene, comm=comm)
    elapsed = time.perf_counter() - started
    summary, reference = result.summary, result.summary["reference"]
    return {
        "n": n, "operator": operator, "linear_solver": linear_solver, "ranks": comm.Get_size(),
        "wall_time": elapsed, "setup_time": summary["setup_time"], "solve_time": summary["solve_time"],
        "active_set_iterations": summary["active_set_iterations"],
        "ksp_iterations": summary["ksp_iterations"],
        "ksp_iterations_per_step": summary["ksp_iterations_per_step"],
        "matvecs": summary["matvecs"],
        "error_max_pressure": reference["error_max_pressure"],
        "error_approach": reference["error_approach"],
        "error_contact_area": reference["error_contact_area"],
        "error_pressure_l2": reference["error_pressure_l2"],
        "load_error": summary["load_error"],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128, 256, 512, 1024])
    parser.add_argument("--dense-max", type=int, default=64, help="largest n for the dense operator")
    parser.add_argument("--rtol", type=float, default=1e-10)
    parser.add_argument("--time-limit", type=float, default=60.0,
                        help="skip larger FFT grids once one took longer than this (s)")
    parser.add_argument("--json", help="write the rows to this JSON file")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    rows = []
    header = (f"{'n':>5} {'operator':>8} {'solver':>6} {'time s':>8} {'setup':>7} {'AS':>3} {'KSP':>6} "
              f"{'matvec':>6} {'err p0':>9} {'err delta':>9} {'err area':>9} {'err L2':>9}")
    if comm.Get_rank() == 0:
        print(f"# Hertz benchmark on {comm.Get_size()} rank(s), {platform.processor() or platform.machine()}")
        print(header)
    cases = []
    for n in args.sizes:
        if n <= args.dense_max:
            cases += [(n, "dense", "direct"), (n, "dense", "gmres")]
        cases.append((n, "fft", "gmres"))
    fft_too_slow = False
    for n, operator, linear_solver in cases:
        if operator == "fft" and fft_too_slow:
            continue
        row = run_case(n, operator, linear_solver, args.rtol, comm)
        rows.append(row)
        if operator == "fft" and row["wall_time"] > args.time_limit:
            fft_too_slow = True
        if comm.Get_rank() == 0:
            print(f"{n:5d} {operator:>8} {linear_solver:>6} {row['wall_time']:8.2f} {row['setup_time']:7.2f} "
                  f"{row['active_set_iterations']:3d} {row['ksp_iterations']:6d} {row['matvecs']:6d} "
                  f"{row['error_max_pressure']:9.2e} {row['error_approach']:9.2e} "
                  f"{row['error_contact_area']:9.2e} {row['error_pressure_l2']:9.2e}", flush=True)
    if comm.Get_rank() == 0 and args.json:
        with open(args.json, "w") as stream:
            json.dump({"machine": platform.uname()._asdict(), "rtol": args.rtol, "rows": rows}, stream, indent=2)


if __name__ == "__main__":
    main()
