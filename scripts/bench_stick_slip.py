#!/usr/bin/env python
"""Benchmark: one shift solve (stick and slip, force control) against the frictionless solve of
the same scene (issue 26, acceptance 6).

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/bench_stick_slip.py \
        [--sizes 256 512 1024] [--repeats 3] [--markdown docs/bench_stick_slip.md] [--json F]

The paper's Hertz case (two steel bodies: K2 = 0; FFT operator, summary only) on n x n patches,
frictionless, and with friction.regime = "shift", mu = 0.5 and a tangential force of 0.5 mu P
along x; and a load history of ten states to that force (F_k = k/10 of it, the normal force
unchanged) against the one shift solve.  Each run is a process of its own (its peak resident
memory by GNU time); the times are the solve's own (``solve()``), medians of the repeats, the
cases of a grid run interleaved (a slow phase of a shared machine falls on each); the ratios are
taken between the medians of the same run.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/bench_stick_slip.py --scene rough \
        [--sizes 256 512 1024] [--coupled-up-to 512] [--markdown docs/bench_stick_slip_rough.md]

``--scene rough`` (issue 29): a generated periodic surface (H 0.8, rms slope 0.1, roll-off
0.25 mm, short cutoff 4 patches of 256^2; rigid on steel, 1 mm square, the exact periodic kernel)
at 1000 N (about 9 % in contact), frictionless, under 0.5 mu P with mu = 0.5 decoupled (Goodman:
one stick-slip solve at the frictionless pressure) and fully coupled (rigid on steel: the
Panagiotopoulos passes, up to ``--coupled-up-to``).
"""

import json
import os
import sys
import time

import harness

HERTZ_FORCE = 88960.0


ROUGH_FORCE = 1000.0


def rough_scene(n, kind):
    """``--scene rough``'s scene: ``kind`` "frictionless", "decoupled" or "full"."""
    from contactpetsc.builders import periodic_rough

    data = periodic_rough(n, ROUGH_FORCE, seed=1, short_cutoff=4.0 / min(n, 256))
    data["output"] = {"formats": ["summary"]}
    if kind != "frictionless":
        data["friction"] = {"coefficient": 0.5, "regime": "shift", "coupling": kind}
        data["tangential"] = {"force": [0.25 * ROUGH_FORCE, 0.0]}
    return data


def hertz_scene(n, kind):
    """The Hertz case's scene: ``kind`` "frictionless", "shift" or "history"."""
    from contactpetsc.builders import hertz

    mu = 0.5
    data = hertz(
        n,
        solver={"operator": "fft", "method": "cg"},
        output={"formats": ["summary"]},
        friction={"coefficient": mu, "regime": "shift"} if kind == "shift" else None,
    )
    if kind == "shift":
        data["tangential"] = {"force": [0.5 * mu * HERTZ_FORCE, 0.0]}
    if kind == "history":
        del data["load"]
        data["friction"] = {"coefficient": mu, "regime": "shift"}
        data["history"] = [
            {"normal_force": HERTZ_FORCE, "tangential_force": [0.05 * k * mu * HERTZ_FORCE, 0.0]}
            for k in range(1, 11)
        ]
    return data


def case(n, kind):
    """One solve in this process; prints one JSON line."""
    from mpi4py import MPI

    from contactpetsc.scene import scene_from_dict
    from contactpetsc.solver import solve

    rough = kind in ("frictionless-rough", "decoupled", "full")
    data = rough_scene(n, kind.replace("-rough", "")) if rough else hertz_scene(n, kind)
    scene = scene_from_dict(data)
    started = time.perf_counter()
    summary = solve(scene, comm=MPI.COMM_SELF).summary
    elapsed = time.perf_counter() - started
    tangential = summary.tangential
    row = {
        "n": n,
        "kind": kind,
        "time": elapsed,
        "normal_iterations": summary.solve.iterations,
        "relative_area": summary.rough.relative_area if summary.rough else None,
        "tangential_iterations": tangential.iterations if tangential else None,
        "tangential_products": tangential.products if tangential else None,
        "tangential_time": tangential.time if tangential else None,
        "coupling_passes": tangential.coupling_passes if tangential else None,
        "stick_area": tangential.stick_area if tangential else None,
        "shift": tangential.shift[0] if tangential else None,
        "state_iterations": [state.tangential.iterations for state in summary.history or []],
    }
    print(json.dumps(row), flush=True)


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--case":
        case(int(sys.argv[2]), sys.argv[3])
        return
    parser = harness.parser(__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024])
    parser.add_argument(
        "--history-up-to", type=int, default=1024, help="the largest grid of the history case"
    )
    parser.add_argument("--scene", choices=("hertz", "rough"), default="hertz")
    parser.add_argument(
        "--coupled-up-to", type=int, default=512, help="the largest grid of the coupled rough case"
    )
    args = parser.parse_args()
    harness.require_pinned()
    if args.scene == "rough":
        rough(args)
        return
    records, rows = [], []
    for n in args.sizes:
        kinds = ["frictionless", "shift"] + (["history"] if n <= args.history_up_to else [])
        measured = harness.json_cases(
            os.path.abspath(__file__), [(n, kind) for kind in kinds], args.repeats
        )
        plain, shift = measured[:2]
        history = measured[2] if len(measured) > 2 else None
        records += [plain, shift] + ([history] if history else [])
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
                f"{history['time']:.2f}" if history else "-",
                f"{history['time'] / shift['time']:.1f}" if history else "-",
            )
        )
        print(f"{n}: frictionless {plain['time']:.2f} s, shift {shift['time']:.2f} s", flush=True)
    harness.write(
        args,
        "Stick and slip: one shift solve against the frictionless solve",
        __doc__.split("\n\n")[2].strip(),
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
            "10-state history s",
            "history / shift",
        ],
        rows,
        records,
    )


def rough(args):
    """``--scene rough``: the table of the periodic surface's three solves a grid."""
    records, rows = [], []
    for n in args.sizes:
        kinds = ["frictionless-rough", "decoupled"] + (["full"] if n <= args.coupled_up_to else [])
        measured = harness.json_cases(
            os.path.abspath(__file__), [(n, kind) for kind in kinds], args.repeats
        )
        plain, goodman = measured[:2]
        full = measured[2] if len(measured) > 2 else None
        records += [plain, goodman] + ([full] if full else [])
        rows.append(
            (
                f"{n}^2",
                f"{100 * plain['relative_area']:.1f}",
                f"{plain['time']:.2f}",
                plain["normal_iterations"],
                f"{goodman['time']:.2f}",
                goodman["tangential_iterations"],
                goodman["tangential_products"],
                f"{goodman['time'] / plain['time']:.1f}",
                f"{goodman['peak_mb'] / plain['peak_mb']:.2f}",
                f"{full['time']:.2f}" if full else "-",
                full["coupling_passes"] if full else "-",
                f"{full['time'] / plain['time']:.1f}" if full else "-",
                f"{full['peak_mb'] / plain['peak_mb']:.2f}" if full else "-",
            )
        )
        print(f"{n}: frictionless {plain['time']:.2f} s, shift {goodman['time']:.2f} s", flush=True)
    harness.write(
        args,
        "Stick and slip on a periodic rough surface: one shift solve against the frictionless one",
        __doc__.split("\n\n")[4].strip(),
        [
            "grid",
            "contact %",
            "frictionless s",
            "CG iterations",
            "decoupled shift s",
            "stick-slip iterations",
            "products",
            "time ratio",
            "memory ratio",
            "coupled shift s",
            "passes",
            "time ratio",
            "memory ratio",
        ],
        rows,
        records,
    )


if __name__ == "__main__":
    main()
