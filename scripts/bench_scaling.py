#!/usr/bin/env python
"""Benchmark: strong and weak scaling under mpiexec, with every rank's peak memory.

    python scripts/bench_scaling.py [--strong 2048 4096] [--weak 1024] [--ranks 1 2 4] [--repeat 3]
                                    [--launcher mpiexec] [--markdown FILE] [--json FILE] [--plot
                                    FILE] [--scene hertz|rough]

The paper's Hertz scene (frictionless, FFT operator, constrained CG from its
nested start, summary only), or with ``--scene rough`` issue 29's periodic
self-affine surface (scripts/rough_peers.py's, 200 N: about 2 % in contact,
spectral kernel), each case in its own ``mpiexec -n P`` with one BLAS thread
per rank.  Strong scaling: the same ``n x n`` blanket on 1, 2,
4 ranks; weak scaling: ``n^2 / P`` patches per rank fixed (``n sqrt(P)``
rounded to a multiple of 16).  Reported: wall time of the solve (median of
``--repeat``; every run listed), parallel efficiency against one rank
(strong: ``T1 / (P TP)``, weak: ``T1 / TP``), and the largest and smallest
per-rank peak resident memory (``getrusage``: what GNU ``time -f %M`` prints
for each process), with its ratio to the one-rank peak.  On a machine with
fewer cores than ranks the runs are oversubscribed: the table says so.
"""

import argparse
import json
import math
import os
import resource
import statistics
import time

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _scene(n, output, kind):
    from contactpetsc.builders import build, hertz, periodic_rough

    outputs = {"directory": output} if output else None
    if kind == "rough":
        # issue 29: the generated surface of scripts/rough_peers.py at 2 % contact, spectral kernel
        data = periodic_rough(n, 200.0, short_cutoff=4.0 / min(n, 256))
        data.update(influence={"kernel": "spectral"}, solver={"rtol": 1e-12})
        if outputs:
            data["output"] = outputs
        return build(data)
    return build(hertz(n, solver={"operator": "fft", "method": "cg"}, output=outputs))


def case(n, output, kind="hertz"):
    from mpi4py import MPI

    from contactpetsc.solver import solve

    comm = MPI.COMM_WORLD
    scene = _scene(n, output, kind)
    comm.Barrier()
    started = time.perf_counter()
    result = solve(scene, comm=comm)
    elapsed = comm.allreduce(time.perf_counter() - started, op=MPI.MAX)
    written = 0.0
    if output:
        from contactpetsc.io import write_result

        memory_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        comm.Barrier()
        began = time.perf_counter()
        write_result(result)
        written = comm.allreduce(time.perf_counter() - began, op=MPI.MAX)
    else:
        memory_before = None
    memory = comm.gather(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, root=0)
    before = comm.gather(memory_before, root=0)
    if comm.Get_rank() == 0:
        summary = result.summary
        print(
            json.dumps(
                {
                    "n": n,
                    "ranks": comm.Get_size(),
                    "time": elapsed,
                    "write_time": written,
                    "iterations": summary.solve.iterations,
                    "max_pressure": summary.normal.max_pressure,
                    "approach": summary.normal.approach,
                    "peak_memory_mb": memory,
                    "peak_before_writing_mb": before,
                }
            )
        )


def run(n, ranks, launcher, output=None, kind="hertz"):
    return harness.case_process(
        __file__,
        n,
        "--scene",
        kind,
        *(["--output", output] if output else []),
        launcher=[launcher, "-n", str(ranks)],
    )


def measure(n, ranks, args):
    rows = [run(n, ranks, args.launcher, kind=args.scene) for _ in range(args.repeat)]
    times = [r["time"] for r in rows]
    return {
        "n": n,
        "ranks": ranks,
        "time": statistics.median(times),
        "runs": times,
        "iterations": rows[0]["iterations"],
        "max_pressure": rows[0]["max_pressure"],
        "peak_max": max(max(r["peak_memory_mb"]) for r in rows),
        "peak_min": min(min(r["peak_memory_mb"]) for r in rows),
    }


def table(title, rows, weak):
    lines = [
        f"### {title}",
        "",
        "| n x n | ranks | patches a rank | solve s (median) | runs | efficiency | CG iterations | "
        "peak MB a rank (max, min) | max / one-rank peak |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    base = {}
    for row in rows:
        key = None if weak else row["n"]
        if row["ranks"] == 1:
            base[key] = row
        one = base.get(key)
        if one is None:
            efficiency = memory = ""
        else:
            speedup = one["time"] / row["time"]
            efficiency = f"{speedup if weak else speedup / row['ranks']:.2f}"
            memory = f"{row['peak_max'] / one['peak_max']:.2f}"
        lines.append(
            f"| {row['n']} | {row['ranks']} | {row['n'] ** 2 // row['ranks']} | {row['time']:.2f} "
            f"| {', '.join(f'{t:.2f}' for t in row['runs'])} | {efficiency} | {row['iterations']} "
            f"| {row['peak_max']:.0f}, {row['peak_min']:.0f} | {memory} |"
        )
        print(lines[-1], flush=True)
    return lines


def main():
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--case", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--output", help=argparse.SUPPRESS)
    parser.add_argument("--strong", type=int, nargs="*", default=[2048, 4096])
    parser.add_argument("--weak", type=int, nargs="*", default=[1024], help="n on one rank")
    parser.add_argument("--ranks", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--launcher", default="mpiexec")
    parser.add_argument("--markdown")
    parser.add_argument("--json")
    parser.add_argument("--plot", help="PNG: time and peak memory a rank against the ranks")
    parser.add_argument(
        "--scene",
        choices=["hertz", "rough"],
        default="hertz",
        help="the paper's Hertz case, or issue 29's periodic rough surface (2 %% contact)",
    )
    args = parser.parse_args()
    if args.case:
        return case(args.case, args.output, args.scene)
    cores = os.cpu_count()
    lines = [
        f"Machine: {cores} cores; one BLAS thread per rank (`OMP_NUM_THREADS=1 "
        "OPENBLAS_NUM_THREADS=1`); runs with more ranks than cores are oversubscribed. Medians of "
        f"{args.repeat}.",
        "",
    ]
    results = {"strong": [], "weak": []}
    for n in args.strong:
        rows = [measure(n, ranks, args) for ranks in args.ranks]
        results["strong"] += rows
        lines += table(f"Strong scaling, {n} x {n}", rows, weak=False) + [""]
    for n in args.weak:
        rows = [measure(16 * round(n * math.sqrt(ranks) / 16), ranks, args) for ranks in args.ranks]
        results["weak"] += rows
        lines += table(f"Weak scaling, {n**2} patches a rank", rows, weak=True) + [""]
    text = "\n".join(lines)
    if args.markdown:
        with open(args.markdown, "w") as handle:
            handle.write(text)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=1)
    if args.plot:
        plot(results, args.plot, cores)
    print(text)


def plot(results, path, cores):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (times, memory) = plt.subplots(1, 2, figsize=(10, 4))
    series = [
        (f"strong {n}²", [r for r in results["strong"] if r["n"] == n])
        for n in sorted({r["n"] for r in results["strong"]})
    ]
    series.append(("weak", results["weak"]))
    for label, rows in series:
        if not rows:
            continue
        ranks = [r["ranks"] for r in rows]
        times.plot(ranks, [r["time"] for r in rows], "o-", label=label)
        memory.plot(ranks, [r["peak_max"] / rows[0]["peak_max"] for r in rows], "o-", label=label)
    ranks = sorted({r["ranks"] for rows in (results["strong"], results["weak"]) for r in rows})
    memory.plot(ranks, [1.0 / p for p in ranks], "k:", label="1/P")
    for axis in (times, memory):
        axis.set_xscale("log", base=2)
        axis.set_xticks(ranks, [str(p) for p in ranks])
        axis.set_xlabel(f"ranks ({cores} cores: beyond that oversubscribed)")
        axis.grid(True, alpha=0.3)
        axis.legend()
    times.set_yscale("log")
    times.set_ylabel("solve time, s (median)")
    memory.set_ylabel("peak memory a rank / one rank's")
    figure.tight_layout()
    figure.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
