"""Cost of the subsurface stresses (issue 13): time per layer against a bare padded FFT pair, and
memory.

Each case runs in its own process (threads pinned): the paper's Hertz case on
an n x n blanket (FFT operator; with friction steel on steel, so K2 = 0 and the
pressure stays Hertzian), solved, then its stress volume computed layer by
layer without writing files.  Printed per case: the surface solve's time and
peak memory, the volume's time per layer, that time as a multiple of one bare
padded real FFT pair (``scipy.fft.rfft2`` + ``irfft2`` of the ``2n x 2n``
array, the unit of ``docs/benchmarks.md`` and of ``scripts/bench_solvers.py``,
whose ``case_fft`` measures it) and of one pruned pair of the FFT operator (its
``transform`` + ``transform_back`` of a field, which skip the padded zeros: about
half a bare pair), both measured in the same process, the table part of a layer,
and the peak memory after the volume (``getrusage``: what GNU ``time -f %M``
prints; the bare pair is timed after that).

    python scripts/bench_subsurface.py [--cases 512:64 2048:32] [--mu 0 0.3] [--markdown
    docs/bench_subsurface.md]
"""

import argparse
import dataclasses
import json
import os
import resource
import statistics
import time

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def case(n, layers, mu):
    import numpy as np
    from bench_solvers import case_fft
    from mpi4py import MPI

    from contactpetsc.builders import STEEL, build, hertz
    from contactpetsc.influence.fft import FFTInfluence
    from contactpetsc.solver import solve
    from contactpetsc.subsurface import add_subsurface

    comm = MPI.COMM_WORLD
    friction = {"coefficient": mu, "compare_frictionless": False} if mu else None
    data = hertz(n, body1=STEEL, body2=STEEL, solver={"operator": "fft"}, friction=friction)
    scene = build(data)  # solved without its volume, which is timed apart below
    started = time.perf_counter()
    result = solve(scene, comm=comm)
    solve_time = time.perf_counter() - started
    solve_peak = peak_mb()
    # the operator's pruned pair on the same grid and ranks (its buffer freed before the volume: not
    # in its peak)
    field, out = np.ones(result.layout.local_shape), np.empty(result.layout.local_shape)
    pairs = []

    def time_pairs(count):
        operator = FFTInfluence(scene.grid, comm, None)
        for _ in range(count):
            comm.Barrier()
            began = time.perf_counter()
            operator.transform_back(operator.transform(field), out)
            pairs.append(time.perf_counter() - began)

    time_pairs(5)
    # the table part of a layer: the quarter tables of every component's parity classes, a block of
    # rows at a time
    from contactpetsc.subsurface.kernels import (
        COMPONENTS,
        component_terms,
        parity_classes,
        quarter_tables,
    )
    from contactpetsc.subsurface.volume import QUARTER_BLOCK_VALUES

    grid = scene.grid
    groups = [
        group
        for component in COMPONENTS
        for group in parity_classes(component_terms(component, 0.5, 0.3, (1.0, mu, 0.0))).values()
    ]
    step = max(1, QUARTER_BLOCK_VALUES // (grid.ny + 2))
    rows = -(-(grid.nx + 1) // comm.Get_size())
    began = time.perf_counter()
    for lo in range(0, rows, step):
        quarter_tables(
            groups, 0.5, lo, min(step, rows - lo), grid.ny, grid.patch_size_x, grid.patch_size_y
        )
    table_time = time.perf_counter() - began
    began = time.perf_counter()
    data["subsurface"] = {
        "depth": 3.0,
        "layers": layers,
        "fields": ["von_mises", "max_shear", "orthogonal_shear"],
    }
    block = add_subsurface(dataclasses.replace(result, scene=build(data)))
    volume_time = time.perf_counter() - began
    volume_peak = peak_mb()
    # the machine's speed drifts: the pair is the median of five before and five after the volume
    time_pairs(5)
    pair = statistics.median(pairs)
    # the bare pair allocates four padded arrays: timed after the volume's peak is read
    bare = case_fft(n)["bare_fft_pair"] if comm.Get_size() == 1 else float("nan")
    if comm.Get_rank() == 0:
        per_layer = volume_time / layers
        print(
            json.dumps(
                {
                    "n": n,
                    "layers": layers,
                    "mu": mu,
                    "ranks": comm.Get_size(),
                    "solve_time": solve_time,
                    "solve_peak_mb": solve_peak,
                    "pair": pair,
                    "bare_pair": bare,
                    "per_layer": per_layer,
                    "pairs_per_layer": per_layer / bare,
                    "operator_pairs_per_layer": per_layer / pair,
                    "table_per_layer": table_time,
                    "peak_mb": volume_peak,
                    "max_von_mises": block.maxima["von_mises"].value,
                    "layer_mb": 6 * 8 * n * n / 2**20,
                }
            )
        )


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--case", help=argparse.SUPPRESS)
    parser.add_argument("--cases", nargs="+", default=["512:64", "2048:32"], help="n:layers")
    parser.add_argument("--mu", type=float, nargs="+", default=[0.0, 0.3])
    parser.add_argument("--markdown")
    args = parser.parse_args()
    if args.case:
        n, layers, mu = args.case.split(":")
        return case(int(n), int(layers), float(mu))
    lines = [
        "| n x n x layers | mu | solve s | solve peak MB | layer s | bare FFT pair s | bare pairs "
        "a layer | operator pair s | operator pairs a layer | tables a layer s | peak MB after the "
        "volume | + MB (one layer = 6 fields) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for spec in args.cases:
        for mu in args.mu:
            row = harness.case_process(__file__, f"{spec}:{mu}")
            lines.append(
                f"| {row['n']} x {row['n']} x {row['layers']} | {mu:g} | {row['solve_time']:.2f} | "
                f"{row['solve_peak_mb']:.0f} | {row['per_layer']:.3f} | {row['bare_pair']:.4f} | "
                f"{row['pairs_per_layer']:.1f} | {row['pair']:.4f} | "
                f"{row['operator_pairs_per_layer']:.1f} | {row['table_per_layer']:.3f} | "
                f"{row['peak_mb']:.0f} | {row['peak_mb'] - row['solve_peak_mb']:.0f} "
                f"({row['layer_mb']:.0f}) |"
            )
            print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.markdown:
        with open(args.markdown, "w") as handle:
            handle.write(text)
    print(text)


if __name__ == "__main__":
    main()
