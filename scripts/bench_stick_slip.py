#!/usr/bin/env python
"""Benchmark: one shift solve (stick and slip, force control) against the frictionless solve of
the same scene (issue 26, acceptance 6).

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/bench_stick_slip.py \
        [--sizes 256 512 1024] [--repeats 3] [--markdown docs/bench_stick_slip.md] [--json F]

The paper's Hertz case (two steel bodies: K2 = 0; FFT operator, summary only) on n x n patches,
frictionless, and with friction.regime = "shift", mu = 0.5 and a tangential force of 0.5 mu P
along x.  Each run is a process of its own (its peak resident memory by GNU time); the times are
the solve's own (``solve()``), medians of the repeats; the ratios are taken between the medians of
the same run.
"""

import json
import os
import sys
import time

import harness

HERTZ_FORCE = 88960.0


def case(n, kind):
    """One solve in this process; prints one JSON line."""
    from mpi4py import MPI

    from contactpetsc.builders import build, hertz
    from contactpetsc.solver import solve

    mu = 0.5
    data = hertz(
        n,
        solver={"operator": "fft", "method": "cg"},
        output={"formats": ["summary"]},
        friction={"coefficient": mu, "regime": "shift"} if kind == "shift" else None,
    )
    if kind == "shift":
        data["tangential"] = {"force": [0.5 * mu * HERTZ_FORCE, 0.0]}
    scene = build(data)
    started = time.perf_counter()
    result = solve(scene, comm=MPI.COMM_SELF)
    elapsed = time.perf_counter() - started
    summary = result.summary
    tangential = summary.tangential
    row = {
        "n": n,
        "kind": kind,
        "time": elapsed,
        "normal_iterations": summary.solve.iterations,
        "tangential_iterations": tangential.iterations if tangential else None,
        "tangential_products": tangential.products if tangential else None,
        "tangential_time": tangential.time if tangential else None,
        "stick_area": tangential.stick_area if tangential else None,
        "shift": tangential.shift[0] if tangential else None,
    }
    print(json.dumps(row), flush=True)


def measure(n, kind, repeats):
    times, peaks, row = [], [], None
    for _ in range(repeats):
        _, peak_kb, completed = harness.run(
            [sys.executable, os.path.abspath(__file__), "--case", str(n), kind]
        )
        if completed.returncode:
            raise RuntimeError(completed.stderr[-2000:])
        row = json.loads(completed.stdout.strip().splitlines()[-1])
        times.append(row["time"])
        peaks.append(peak_kb)
    row.update(time=harness.median(times), peak_mb=harness.median(peaks) / 1024.0)
    return row


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--case":
        case(int(sys.argv[2]), sys.argv[3])
        return
    parser = harness.parser(__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024])
    args = parser.parse_args()
    harness.require_pinned()
    records, rows = [], []
    for n in args.sizes:
        plain = measure(n, "frictionless", args.repeats)
        shift = measure(n, "shift", args.repeats)
        records += [plain, shift]
        rows.append(
            (
                f"{n}^2",
                f"{plain['time']:.2f}",
                plain["normal_iterations"],
                f"{shift['time']:.2f}",
                f"{shift['tangential_time']:.2f}",
                shift["tangential_iterations"],
                shift["tangential_products"],
                f"{shift['time'] / plain['time']:.1f}",
                f"{plain['peak_mb']:.0f}",
                f"{shift['peak_mb']:.0f}",
                f"{shift['peak_mb'] / plain['peak_mb']:.2f}",
            )
        )
        print(f"{n}: frictionless {plain['time']:.2f} s, shift {shift['time']:.2f} s", flush=True)
    harness.write(
        args,
        "Stick and slip: one shift solve against the frictionless solve",
        __doc__.split("\n\n", 2)[2].strip(),
        [
            "grid",
            "frictionless s",
            "CG iterations",
            "shift s",
            "of it tangential s",
            "stick-slip iterations",
            "products",
            "time ratio",
            "frictionless MB",
            "shift MB",
            "memory ratio",
        ],
        rows,
        records,
    )


if __name__ == "__main__":
    main()
