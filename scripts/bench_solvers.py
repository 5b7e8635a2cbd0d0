#!/usr/bin/env python
"""Time to accuracy on the paper's Hertz case: our solvers against the peers.

    python scripts/bench_solvers.py [--sizes 64 128 256 512 1024 2048] [--peers] [--ranks 1 2]
        [--time-limit 300] [--json docs/bench_solvers.json] [--plot docs/bench_solvers.png]

Every case runs in its own process (peak memory is that process's maximum
resident set), one after the other on the same machine in one run:

* ``cg``: contactpetsc's constrained CG (the default), FFT operator;
* ``active-set``: the paper's active set with GMRES, FFT operator;
* with ``--peers``: Tamaas and ContactMechanics through ``scripts/peers.py``
  in their own environment (``--peer-python``), one thread each;
* with ``--ranks 2``: ``cg`` under mpiexec for the parallel efficiency.

For each: wall time (set-up and solve), iterations, operator products and
preconditioner applications, peak memory, and the errors against the exact
Hertz solution (maximum pressure, approach, contact area, relative L2 of the
pressure at the patch centres), computed here the same way for every solver.
The cost of a bare padded real FFT pair (``scipy.fft.rfft2`` + ``irfft2`` of
the ``2n x 2n`` array) and of one of our operator products are measured in
the same run, so the solve time is also given in bare FFT pairs.  Results:
JSON, a markdown table on stdout, and error-against-time plots.
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

import harness
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PEER_PYTHON = os.path.expanduser("~/.local/share/contactpetsc/bench-env/bin/python")
RADII, FORCE, SIZE = (50.8, 101.6), 88960.0, 10.16
E, NU = 2.099e5, 0.3


def hertz_scene(n, method, preconditioner="auto", operator="fft", size=SIZE):
    """The paper's Hertz case on an ``n x n`` blanket of side ``size`` (contactpetsc.builders)."""
    from contactpetsc.builders import build, hertz

    return build(
        hertz(
            n,
            size=size,
            radius_x=RADII[0],
            radius_y=RADII[1],
            force=FORCE,
            solver={
                "method": method,
                "operator": operator,
                "preconditioner": preconditioner,
                "rtol": 1e-10,
                "gap_tolerance": 1e-9,
            },
        )
    )


def exact():
    from contactpetsc.materials import Material, contact_modulus
    from contactpetsc.reference import hertz_elliptic

    steel = Material(E, NU)
    return hertz_elliptic(
        0.5 / RADII[0], 0.5 / RADII[1], FORCE, contact_modulus(steel, steel)
    ), contact_modulus(steel, steel)


def errors(pressure, approach, n):
    solution, _ = exact()
    spacing = SIZE / n
    x = (np.arange(n) + 0.5 - 0.5 * n) * spacing
    reference = solution.pressure(x[:, None], x[None, :])
    out = {
        "error_max_pressure": abs(pressure.max() - solution.max_pressure) / solution.max_pressure,
        "error_contact_area": abs(
            np.count_nonzero(pressure > 0) * spacing**2 - solution.contact_area
        )
        / solution.contact_area,
        "error_pressure_l2": float(
            np.linalg.norm(pressure - reference) / np.linalg.norm(reference)
        ),
    }
    out["error_approach"] = (
        abs(approach - solution.approach) / solution.approach if approach else None
    )
    return out


# -- one case in this process -------------------------------------------------


def case_ours(n, method):
    from mpi4py import MPI

    from contactpetsc.solver import solve

    comm = MPI.COMM_WORLD
    scene = hertz_scene(n, method)
    comm.Barrier()
    started = time.perf_counter()
    result = solve(scene, comm=comm)
    elapsed = time.perf_counter() - started
    pressure = result.gather("pressure")
    memory = comm.allreduce(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    if comm.Get_rank() != 0:
        return None
    summary = result.summary
    row = {
        "solver": method,
        "n": n,
        "ranks": comm.Get_size(),
        "time": elapsed,
        "setup": summary.solve.setup_time,
        "solve": summary.solve.solve_time,
        "iterations": summary.solve.iterations,
        "ksp_iterations": summary.solve.ksp_iterations,
        "matvecs": summary.solve.matvecs,
        "preconditioner_applications": summary.solve.preconditioner_applications,
        "peak_memory_mb": memory / 1024.0,
    }
    row.update(errors(pressure, result.approach, n))
    return row


def case_fft(n, repeat=5):
    """Median time of a bare padded real FFT pair and of one of our operator products."""
    import scipy.fft
    from mpi4py import MPI

    from contactpetsc.grid import Grid
    from contactpetsc.influence import make_operator

    rng = np.random.default_rng(0)
    padded = np.zeros((2 * n, 2 * n))
    padded[:n, :n] = rng.random((n, n))
    spectrum = scipy.fft.rfft2(rng.random((2 * n, 2 * n)))
    operator = make_operator("fft", Grid(n, n, SIZE, SIZE), MPI.COMM_SELF, 2.76e-6)
    field, out = rng.random((n, n)), np.empty((n, n))

    def median(function):
        times = []
        for _ in range(repeat):
            started = time.perf_counter()
            function()
            times.append(time.perf_counter() - started)
        return float(np.median(times))

    bare = median(lambda: scipy.fft.irfft2(scipy.fft.rfft2(padded) * spectrum, s=padded.shape))
    ours = median(lambda: operator._apply(field, out))
    return {"n": n, "bare_fft_pair": bare, "operator_product": ours, "ratio": ours / bare}


def case_skips(n):
    """What a scene does not ask for costs nothing: measured, one process."""
    import dataclasses

    from mpi4py import MPI

    from contactpetsc.io import write_result
    from contactpetsc.scene import Friction, OutputSettings
    from contactpetsc.solver import solve

    comm = MPI.COMM_SELF
    base = hertz_scene(n, "auto")
    rows = {}
    for label, scene in (
        ("frictionless", base),
        (
            "mu 0.5, identical bodies (K2 = 0)",
            dataclasses.replace(base, friction=Friction(0.5, 30.0, True)),
        ),
    ):
        started = time.perf_counter()
        result = solve(scene, comm=comm)
        rows[label] = {
            "time": time.perf_counter() - started,
            "method": result.summary.solve.method,
            "matvecs": result.summary.solve.matvecs,
            "cerruti_term": result.summary.friction is not None
            and result.summary.friction.k2 != 0.0,
        }
    # symmetry: the dense operator on the quarter blanket (64 x 64, the dense limit) against the
    # whole one
    dense = hertz_scene(64, "active-set", operator="dense")
    for label, symmetry in (
        ("dense 64^2, symmetry reduced", "auto"),
        ("dense 64^2, whole blanket", "none"),
    ):
        scene = dataclasses.replace(
            dense, solver=dataclasses.replace(dense.solver, symmetry=symmetry)
        )
        started = time.perf_counter()
        reduced = solve(scene, comm=comm)
        rows[label] = {
            "time": time.perf_counter() - started,
            "unknowns": (reduced.summary.solve.symmetry or {"unknowns": 4096})["unknowns"],
            "max_pressure": reduced.summary.normal.max_pressure,
        }
    # singular-edge machinery: the paper's roller (Fig. 6a's scene) with constant and singular ends
    from contactpetsc import load_scene

    roller = load_scene(os.path.join(ROOT, "configs", "fig06a_roller_singular.toml"), comm=comm)
    for label, edges in (
        ("roller 48 x 96, constant edge elements", "constant"),
        ("roller 48 x 96, singular edge elements", "singular"),
    ):
        scene = dataclasses.replace(
            roller, edge_elements=edges, solver=dataclasses.replace(roller.solver, operator="fft")
        )
        started = time.perf_counter()
        solved = solve(scene, comm=comm)
        rows[label] = {
            "time": time.perf_counter() - started,
            "setup": solved.summary.solve.setup_time,
            "singular_coefficients": scene.grid.nx * scene.grid.ny**2 if edges == "singular" else 0,
        }
    # trimming: the Hertz case on a blanket twice as wide (20 mm), 1024^2, trimmed and whole
    wide = hertz_scene(1024, "auto", size=20.0)
    for label, trim in (
        ("1024^2 on a 20 mm blanket, trimmed", "auto"),
        ("1024^2 on a 20 mm blanket, whole", "none"),
    ):
        scene = dataclasses.replace(wide, solver=dataclasses.replace(wide.solver, trim=trim))
        started = time.perf_counter()
        trimmed = solve(scene, comm=comm)
        rows[label] = {
            "time": time.perf_counter() - started,
            "unknowns": (trimmed.summary.solve.trim or {"patches": 1024 * 1024})["patches"],
            "max_pressure": trimmed.summary.normal.max_pressure,
        }
    with tempfile.TemporaryDirectory() as directory:
        for label, formats in (
            ("write: summary only", ("summary",)),
            ("write: xdmf + vtk + summary + boundary", ("xdmf", "vtk", "summary", "boundary")),
        ):
            settings = OutputSettings(directory=directory, formats=formats)
            started = time.perf_counter()
            paths = write_result(result, settings)
            rows[label] = {"time": time.perf_counter() - started, "files": len(paths)}
    # the subsurface volume: nothing without a [subsurface] table, a few layers with one
    from contactpetsc.scene import Subsurface
    from contactpetsc.subsurface import add_subsurface

    for label, settings in (
        ("subsurface: no [subsurface] table", None),
        ("subsurface: 4 layers to 1 mm", Subsurface(depth=1.0, layers=4)),
    ):
        asked = dataclasses.replace(
            result, scene=dataclasses.replace(result.scene, subsurface=settings)
        )
        started = time.perf_counter()
        block = add_subsurface(asked)
        rows[label] = {
            "time": time.perf_counter() - started,
            "layers": 0 if block is None else block.layers,
        }
    return {"n": n, "skips": rows}


# -- the orchestration --------------------------------------------------------


def run_subprocess(command, env=None, timeout=3600):
    completed = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)
    if completed.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{completed.stderr[-3000:]}")
    lines = [line for line in completed.stdout.splitlines() if line.startswith("{")]
    return json.loads(lines[-1])


def single_thread_env():
    return harness.environment()


def run_ours(n, method, ranks=1):
    command = [sys.executable, os.path.abspath(__file__), "--case", method, "--n", str(n)]
    if ranks > 1:
        from contactpetsc.envcheck import mpi_launcher

        command = [mpi_launcher(), "-n", str(ranks)] + command
    return run_subprocess(command, env=single_thread_env())


def run_peer(n, solver, peer_python, tolerance):
    _, modulus = exact()
    with tempfile.TemporaryDirectory() as directory:
        path = os.path.join(directory, "pressure.npy")
        command = [
            peer_python,
            "-W",
            "ignore",
            os.path.join(ROOT, "scripts", "peers.py"),
            "--solver",
            solver,
            "--n",
            str(n),
            "--size",
            str(SIZE),
            "--radius-x",
            str(RADII[0]),
            "--radius-y",
            str(RADII[1]),
            "--force",
            str(FORCE),
            "--modulus",
            repr(modulus),
            "--tol",
            repr(tolerance),
            "--out",
            path,
        ]
        wrapper = [sys.executable, os.path.abspath(__file__), "--measure"] + command
        row = run_subprocess(wrapper, env=single_thread_env())
        pressure = np.load(path)
    row.update(errors(pressure, row.get("approach") if solver == "contactmechanics" else None, n))
    row["ranks"] = 1
    return row


def measure(command):
    """Run ``command``, print its JSON line with the child's peak memory added."""
    completed = subprocess.run(command, capture_output=True, text=True)
    if completed.returncode != 0:
        sys.stderr.write(completed.stderr)
        return completed.returncode
    row = json.loads([line for line in completed.stdout.splitlines() if line.startswith("{")][-1])
    row["peak_memory_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(json.dumps(row))
    return 0


def table(rows, pairs):
    lines = [
        "| n | solver | ranks | time s | set-up s | iterations | products | precond. | time in FFT "
        "pairs | peak MB | err p0 | err δ | err area | err L2 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        pair = pairs.get(row["n"], {}).get("bare_fft_pair")
        cost = f"{row['time'] / pair:.0f}" if pair and row["solver"] in ("cg", "active-set") else ""

        def number(key, fmt, row=row):
            value = row.get(key)
            return "" if value is None else format(value, fmt)

        lines.append(
            f"| {row['n']} | {row['solver']} | {row['ranks']} | {row['time']:.2f} | "
            f"{row['setup']:.2f} | {number('iterations', 'd')} | {number('matvecs', 'd')} | "
            f"{number('preconditioner_applications', 'd')} | {cost} | "
            f"{number('peak_memory_mb', '.0f')} | {row['error_max_pressure']:.2e} | "
            f"{number('error_approach', '.2e')} | {row['error_contact_area']:.2e} | "
            f"{row['error_pressure_l2']:.2e} |"
        )
    return "\n".join(lines)


def equal_error_ratios(rows):
    """Our time at a peer's L2 error (log-log interpolation of our curve) over the peer's time."""
    ours = sorted(
        (r["error_pressure_l2"], r["time"]) for r in rows if r["solver"] == "cg" and r["ranks"] == 1
    )
    if len(ours) < 2:
        return []
    errors_ours = np.log([e for e, _ in ours][::-1])
    times_ours = np.log([t for _, t in ours][::-1])
    out = []
    for row in rows:
        if row["solver"] not in ("tamaas", "contactmechanics"):
            continue
        target = np.log(row["error_pressure_l2"])
        if not errors_ours[0] <= target <= errors_ours[-1]:
            continue
        our_time = float(np.exp(np.interp(target, errors_ours, times_ours)))
        out.append(
            {
                "peer": row["solver"],
                "n": row["n"],
                "error_pressure_l2": row["error_pressure_l2"],
                "peer_time": row["time"],
                "our_time": our_time,
                "ratio": our_time / row["time"],
            }
        )
    return out


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for solver in ("cg", "active-set", "tamaas", "contactmechanics"):
        chosen = sorted(
            (r for r in rows if r["solver"] == solver and r["ranks"] == 1), key=lambda r: r["n"]
        )
        if not chosen:
            continue
        axes[0].loglog(
            [r["time"] for r in chosen],
            [r["error_pressure_l2"] for r in chosen],
            "o-",
            label=solver,
        )
        axes[1].loglog([r["n"] for r in chosen], [r["time"] for r in chosen], "o-", label=solver)
    axes[0].set_xlabel("wall time (s)")
    axes[0].set_ylabel("relative L2 error of the pressure")
    axes[0].set_title("error against time, Hertz case, one core")
    axes[1].set_xlabel("n (n x n grid)")
    axes[1].set_ylabel("wall time (s)")
    axes[1].set_title("time against grid size")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512, 1024, 2048])
    parser.add_argument("--methods", nargs="+", default=["cg", "active-set"])
    parser.add_argument("--peers", action="store_true")
    parser.add_argument("--peer-python", default=PEER_PYTHON)
    parser.add_argument("--peer-tol", type=float, default=1e-10)
    parser.add_argument("--ranks", type=int, nargs="+", default=[1])
    parser.add_argument(
        "--time-limit",
        type=float,
        default=300.0,
        help="skip a solver at the next size once its predicted time (8x) exceeds this",
    )
    parser.add_argument(
        "--skips", type=int, default=512, help="grid of the skip measurements (0: none)"
    )
    parser.add_argument("--json")
    parser.add_argument("--plot")
    parser.add_argument("--case", help=argparse.SUPPRESS)
    parser.add_argument("--n", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--measure", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.measure:
        return measure(args.measure)
    if args.case:
        if args.case == "fft":
            row = case_fft(args.n)
        elif args.case == "skips":
            row = case_skips(args.n)
        else:
            row = case_ours(args.n, args.case)
        if row is not None:
            print(json.dumps(row))
        return 0
    solvers = list(args.methods) + (["tamaas", "contactmechanics"] if args.peers else [])
    rows, pairs, last_time, skipped = [], {}, {}, []
    for n in args.sizes:
        pairs[n] = run_subprocess(
            [sys.executable, os.path.abspath(__file__), "--case", "fft", "--n", str(n)],
            env=single_thread_env(),
        )
        print(
            f"# n = {n}: bare padded FFT pair {pairs[n]['bare_fft_pair']:.4f} s, our operator "
            f"product {pairs[n]['operator_product']:.4f} s (ratio {pairs[n]['ratio']:.2f})",
            flush=True,
        )
        for solver in solvers:
            for ranks in args.ranks if solver == "cg" else [1]:
                key = (solver, ranks)
                if key in last_time and 8 * last_time[key] > args.time_limit:
                    skipped.append(
                        f"{solver} on {ranks} rank(s) at n = {n}: predicted "
                        f"{8 * last_time[key]:.0f} s > --time-limit {args.time_limit:g} s"
                    )
                    print(f"# skipped {skipped[-1]}", flush=True)
                    continue
                if solver in ("tamaas", "contactmechanics"):
                    row = run_peer(n, solver, args.peer_python, args.peer_tol)
                else:
                    row = run_ours(n, solver, ranks)
                rows.append(row)
                last_time[key] = row["time"]
                print(json.dumps(row), flush=True)
    skips = None
    if args.skips:
        skips = run_subprocess(
            [sys.executable, os.path.abspath(__file__), "--case", "skips", "--n", str(args.skips)],
            env=single_thread_env(),
        )
        for label, item in skips["skips"].items():
            print(
                f"# skip: {label}: "
                + ", ".join(
                    f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in item.items()
                ),
                flush=True,
            )
    report = {
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "rows": rows,
        "fft": list(pairs.values()),
        "equal_error": equal_error_ratios(rows),
        "skipped": skipped,
        "skips": skips,
    }
    print(table(rows, pairs))
    for item in report["equal_error"]:
        print(
            f"# at the L2 error of {item['peer']} on {item['n']}^2 "
            f"({item['error_pressure_l2']:.2e}): ours {item['our_time']:.2f} s against "
            f"{item['peer_time']:.2f} s, ratio {item['ratio']:.3f}"
        )
    if args.json:
        with open(args.json, "w") as stream:
            json.dump(report, stream, indent=1)
    if args.plot:
        plot(rows, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
