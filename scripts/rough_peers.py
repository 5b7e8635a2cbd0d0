"""Periodic rough contact side by side with Tamaas and ContactMechanics (issue 29, acceptance 2
and a first look at 4): the same generated surface, load and kernel (``influence.kernel =
"spectral"``), the pressure fields compared, with and without a hardness cap.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/rough_peers.py \\
        --peer-python /path/to/peers-venv/bin/python --sizes 128 256 512 --repeats 3 \\
        --markdown docs/rough_peers.md --json docs/rough_peers.json

``--hardness-up-to N`` (default 512) runs the hardness-capped case at the sizes up to N only
(ContactMechanics's capped solver takes minutes beyond); ``--peers`` picks the peers.

Each solve is a process of its own (the harness: pinned threads, GNU time's peak memory): ours
(``--case ours``: the scene built here, solved, its pressure saved) and each peer's, run by the
peers' interpreter on this script (``--peer NAME``: they pin other numpy versions).  The surface
is written once a size by ``contactpetsc surface``; every solver reads that file.

* Tamaas 2.9.0: ``ModelFactory.createModel(basic_2d)`` (periodic), ``PolonskyKeerRey``, the mean
  pressure given; its rigid surface is ``-gap``; no hardness.
* ContactMechanics 1.8.3: ``PeriodicFFTElasticHalfSpace`` (contact modulus) with its
  ``constrained_conjugate_gradients`` on a ``SurfaceTopography.Topography``, the total force given,
  ``hardness`` as a force per pixel.
"""

import json
import os
import sys
import tempfile
import time

import harness
import numpy as np

SIZE = 1.0  # mm, the blanket
MODULUS, POISSON = 2.1e5, 0.3
CONTACT_MODULUS = MODULUS / (1 - POISSON**2)
SURFACE = dict(hurst=0.8, rms_slope=0.1, rolloff_wavelength=0.25, seed=1)
# the loads: about 2 % and 10 % of the area in contact at 256^2
LOADS = (200.0, 1000.0)
HARDNESS = 5000.0
TOLERANCE = 1e-12
# Tamaas's own error measure stalls about 1e-13..1e-12 on these surfaces (at 512^2 it ran 20
# minutes without reaching 1e-12): it is given 1e-10, and its answer still agrees to ~1e-11
TAMAAS_TOLERANCE = 1e-10


def scene(n, force, hardness=None):
    materials = {
        "body1": {"rigid": True},
        "body2": {"young_modulus": MODULUS, "poisson_ratio": POISSON},
    }
    if hardness:
        materials["hardness"] = hardness
    return {
        "title": f"rough {n}",
        "geometry": {"type": "self_affine", "short_cutoff": 4.0 * SIZE / min(n, 256), **SURFACE},
        "materials": materials,
        "load": {"normal_force": force},
        "blanket": {
            "size_x": SIZE,
            "size_y": SIZE,
            "patches_x": n,
            "patches_y": n,
            "periodic": True,
        },
        "influence": {"kernel": "spectral"},
        "solver": {"rtol": TOLERANCE},
        "output": {"formats": ["summary"]},
    }


def case_ours(n, force, hardness, out):
    from mpi4py import MPI

    from contactpetsc.scene import scene_from_dict
    from contactpetsc.solver import solve

    started = time.perf_counter()
    result = solve(scene_from_dict(scene(n, force, hardness or None)), comm=MPI.COMM_SELF)
    elapsed = time.perf_counter() - started
    np.save(out, result.pressure)
    summary = result.summary
    return {
        "time": elapsed,
        "iterations": summary.solve.iterations,
        "contact_fraction": summary.normal.contact_area / SIZE**2,
    }


def peer_tamaas(gap, force):
    import tamaas as tm

    tm.set_log_level(tm.LogLevel.error)
    n = gap.shape[0]
    started = time.perf_counter()
    model = tm.ModelFactory.createModel(tm.model_type.basic_2d, [SIZE, SIZE], [n, n])
    model.E, model.nu = MODULUS, POISSON
    solver = tm.PolonskyKeerRey(model, -gap, TAMAAS_TOLERANCE)
    solver.setMaxIterations(20000)
    solver.solve(force / SIZE**2)
    elapsed = time.perf_counter() - started
    return np.array(model.traction, copy=True).reshape(n, n), elapsed, None


def peer_contactmechanics(gap, force, hardness):
    from ContactMechanics import PeriodicFFTElasticHalfSpace
    from ContactMechanics.Optimization.ConstrainedConjugateGradients import (
        constrained_conjugate_gradients,
    )
    from SurfaceTopography import Topography

    n = gap.shape[0]
    pixel = (SIZE / n) ** 2
    started = time.perf_counter()
    substrate = PeriodicFFTElasticHalfSpace((n, n), CONTACT_MODULUS, physical_sizes=(SIZE, SIZE))
    topography = Topography(-gap, physical_sizes=(SIZE, SIZE), periodic=True)
    options = dict(
        external_force=force,
        pentol=TOLERANCE * float(np.ptp(gap)),
        forcetol=TOLERANCE,
        thermotol=TOLERANCE,
        maxiter=100000,
    )
    if hardness:
        options["hardness"] = hardness * pixel
    solved = constrained_conjugate_gradients(substrate, topography, **options)
    elapsed = time.perf_counter() - started
    return np.asarray(solved.jac) / pixel, elapsed, int(solved.nit)


def peer_main(argv):
    """In the peers' environment: ``--peer NAME GAP FORCE HARDNESS OUT``; one JSON line."""
    name, gap_path, force, hardness, out = argv
    gap, force, hardness = np.load(gap_path), float(force), float(hardness)
    if name == "tamaas":
        pressure, elapsed, iterations = peer_tamaas(gap, force)
    else:
        pressure, elapsed, iterations = peer_contactmechanics(gap, force, hardness)
    np.save(out, pressure)
    print(json.dumps({"time": elapsed, "iterations": iterations}))


def _peer(python, name, gap, force, hardness, out, repeats):
    times, peaks, row = [], [], None
    for _ in range(repeats):
        command = [
            python,
            os.path.abspath(__file__),
            "--peer",
            name,
            gap,
            str(force),
            str(hardness),
            out,
        ]
        _, peak_kb, completed = harness.run(command)
        if completed.returncode:
            raise RuntimeError(completed.stderr[-2000:])
        row = json.loads(completed.stdout.strip().splitlines()[-1])
        times.append(row["time"])
        peaks.append(peak_kb)
    row.update(time=harness.median(times), peak_mb=harness.median(peaks) / 1024.0)
    return row


def _difference(ours, theirs):
    return float(np.abs(theirs - ours).max() / np.abs(ours).max())


def run_case(args, folder, n, force, hardness):
    toml = os.path.join(folder, f"rough_{n}.toml")
    gap = os.path.join(folder, f"gap_{n}.npy")
    if not os.path.exists(gap):
        from contactpetsc.builders import to_toml

        with open(toml, "w") as stream:
            stream.write(to_toml(scene(n, force)))
        _, _, completed = harness.run(
            harness.contactpetsc("surface", toml, "--output", gap, "--quiet")
        )
        if completed.returncode:
            raise RuntimeError(completed.stderr[-2000:])
    ours_path = os.path.join(folder, "ours.npy")
    ours = harness.json_case(__file__, [n, force, hardness, ours_path], args.repeats)
    pressure = np.load(ours_path)
    row = {"n": n, "force": force, "hardness": hardness or None, "ours": ours}
    peers = [name for name in args.peers if name == "contactmechanics" or not hardness]
    for name in peers:
        out = os.path.join(folder, f"{name}.npy")
        row[name] = _peer(args.peer_python, name, gap, force, hardness, out, args.repeats)
        row[name]["max_difference"] = _difference(pressure, np.load(out))
    return row


def _ratios(row):
    """Our time and peak memory over the faster peer's (its time; the memory of that peer)."""
    peers = [row[name] for name in ("tamaas", "contactmechanics") if name in row]
    if not peers:
        return None, None
    fastest = min(peers, key=lambda peer: peer["time"])
    ours = row["ours"]
    return ours["time"] / fastest["time"], ours["peak_mb"] / fastest["peak_mb"]


def _cells(row):
    cells = [
        f"{row['n']}²",
        f"{row['force']:g}",
        "-" if not row["hardness"] else f"{row['hardness']:g}",
    ]
    ours = row["ours"]
    cells += [
        f"{ours['contact_fraction']:.4f}",
        f"{ours['iterations']}",
        f"{ours['time']:.3g}",
        f"{ours['peak_mb']:.0f}",
    ]
    for name in ("tamaas", "contactmechanics"):
        peer = row.get(name)
        if peer is None:
            cells += ["-", "-", "-", "-"]
            continue
        iterations = "-" if peer["iterations"] is None else str(peer["iterations"])
        cells += [
            f"{peer['max_difference']:.1e}",
            iterations,
            f"{peer['time']:.3g}",
            f"{peer['peak_mb']:.0f}",
        ]
    time_ratio, memory_ratio = _ratios(row)
    cells += ["-" if time_ratio is None else f"{time_ratio:.3f}"]
    cells += ["-" if memory_ratio is None else f"{memory_ratio:.2f}"]
    return cells


HEADERS = [
    "grid",
    "load N",
    "hardness MPa",
    "contact fraction",
    "our CG iterations",
    "our time s",
    "our peak MB",
    "Tamaas: max difference",
    "iterations",
    "time s",
    "peak MB",
    "ContactMechanics: max difference",
    "iterations",
    "time s",
    "peak MB",
    "our time / faster peer's",
    "our memory / its",
]


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--peer":
        return peer_main(sys.argv[2:])
    if len(sys.argv) > 1 and sys.argv[1] == "--case":
        n, force, hardness, out = sys.argv[2:]
        print(json.dumps(case_ours(int(n), float(force), float(hardness), out)))
        return None
    parser = harness.parser(__doc__.split("\n\n")[0])
    parser.add_argument("--peer-python", required=True, help="the peers' environment's python")
    parser.add_argument("--sizes", type=int, nargs="+", default=[128, 256])
    parser.add_argument("--hardness-up-to", type=int, default=512)
    parser.add_argument(
        "--peers", nargs="+", default=["tamaas", "contactmechanics"], help="which peers run"
    )
    args = parser.parse_args()
    harness.require_pinned()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for n in args.sizes:
            capped = [(LOADS[1], HARDNESS)] if n <= args.hardness_up_to else []
            for force, hardness in [(load, 0.0) for load in LOADS] + capped:
                rows.append(run_case(args, folder, n, force, hardness))
                print(" | ".join(_cells(rows[-1])), flush=True)
    text = (
        "`scripts/rough_peers.py` (medians of the repeats, each solve a process of its own, one "
        "thread): a generated self-affine surface (H 0.8, rms slope 0.1, roll-off 0.25 mm, short "
        "cutoff 4 mm / min(n, 256), seed 1) on a 1 x 1 mm periodic steel half-space, written once "
        "by `contactpetsc surface`; every solver on the same gap and load with the spectral kernel "
        "and a tolerance of 1e-12 (Tamaas 1e-10, its measure stalls below); the differences are "
        "the largest |p - p_ours| over the largest "
        "p. Times are each solver's own solve, set-up included, process start excluded; peak "
        "memory is the process's (GNU time), the interpreter and its libraries included."
    )
    harness.write(
        args,
        "Periodic rough contact beside Tamaas and ContactMechanics",
        text,
        HEADERS,
        [_cells(r) for r in rows],
        rows,
    )
    return None


if __name__ == "__main__":
    main()
