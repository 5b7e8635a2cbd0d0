#!/usr/bin/env python
"""Side by side with CONTACT (Vollebregt; the field's reference for shifts and rolling) on the
shift problems of issue 26 (acceptance 7): answers and times on the same grids.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/bench_contact.py \
        --contact PATH/bin/contact_linux64_gf [--repeats 3] [--markdown docs/bench_contact.md] \
        [--json docs/bench_contact.json] [--only cattaneo]

CONTACT is built from its public source with ``../shared/peers/contact/`` (a gfortran port; one
core, MKL and OpenMP threads 1).  Both solve the same problem on the same grid (element centres,
piecewise-constant tractions):

* ``cattaneo``: configs/cattaneo.toml, two steel bodies (E 210 GPa, nu 0.3; G 80769 MPa), a
  sphere R 10 mm pressed by 100 N and pulled by Fx = 0.5 mu P (mu 0.5), on n x n patches of the
  0.4 mm square (a/h = 27 at 128^2).  Identical bodies: CONTACT's Johnson process is exact.
* ``roller``: a rigid crowned roller with sharp ends (R 5 mm, crown radius 200 mm, length 6 mm)
  on a steel half-space (E 210 GPa, nu 0.3), 2000 N, pulled by Fx = 0.5 mu P (mu 0.3); the
  blanket is the roller's footprint (0.8 x 6 mm).  Dissimilar bodies, fully coupled: CONTACT's
  Panagiotopoulos process (MAXOUT 30) against ``coupling = "full"``; the rigid roller is
  CONTACT's body 1 with G1 = 1e12 MPa.

CONTACT prints the traction on its body 1 (``-q`` of ours: ours is the one body 1 exerts on body
2); its rigid shift and ours agree in sign.  Compared: the shift (CONTACT's from its stick
elements, ``W = -u_x``, six digits; its printed total has four), the stick and contact areas (its
element counts), the largest pressure, and the L2 difference of the traction fields relative to
ours.  Times: each run a process of its own (median of the repeats); contactpetsc's solve time
(``solve()``) and its whole process (interpreter, imports, the plan) are both shown; CONTACT's is
its process's (it has no start-up to speak of).  CONTACT's tolerance EPS 1e-6 (relative, its
default), contactpetsc's rtol 1e-10.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

import harness
import numpy as np

STEEL_E, STEEL_NU = 210000.0, 0.3
STEEL_G = STEEL_E / (2.0 * (1.0 + STEEL_NU))
CASES = {
    "cattaneo": {
        "sizes": [(64, 64), (128, 128), (256, 256), (512, 512)],
        "blanket": (0.4, 0.4),
        "curvatures": (1.0 / 20.0, 1.0 / 20.0),
        "force": 100.0,
        "mu": 0.5,
        "ratio": 0.5,
    },
    "roller": {
        "sizes": [(48, 64), (96, 128), (192, 256), (384, 512)],
        "blanket": (0.8, 6.0),
        "curvatures": (1.0 / 10.0, 1.0 / 400.0),
        "force": 2000.0,
        "mu": 0.3,
        "ratio": 0.5,
    },
}
CONTACT_EPS = 1e-6


def scene_data(name, nx, ny):
    """The contactpetsc scene of a case."""
    from contactpetsc.builders import hertz, roller

    case = CASES[name]
    solver = {"operator": "fft", "method": "cg", "rtol": 1e-10}
    output = {"formats": ["summary"]}
    steel = {"young_modulus": STEEL_E, "poisson_ratio": STEEL_NU}
    friction = {"coefficient": case["mu"], "regime": "shift"}
    if name == "cattaneo":
        data = hertz(
            nx,
            ny,
            size=case["blanket"][0],
            size_y=case["blanket"][1],
            radius_x=10.0,
            radius_y=10.0,
            force=case["force"],
            body1=steel,
            body2=steel,
            solver=solver,
            friction=friction,
            output=output,
        )
    else:
        data = roller(
            nx,
            ny,
            size_x=case["blanket"][0],
            length=case["blanket"][1],
            radius=5.0,
            crown_radius=200.0,
            force=case["force"],
            body2=steel,
            solver=solver,
            friction=dict(friction, coupling="full"),
            output=output,
        )
        data["blanket"]["size_y"] = case["blanket"][1]
    data["tangential"] = {"force": [case["ratio"] * case["mu"] * case["force"], 0.0]}
    return data


def ours(name, nx, ny, traction_file):
    """One contactpetsc solve in this process; prints one JSON line, saves q_x."""
    from mpi4py import MPI

    from contactpetsc.builders import build
    from contactpetsc.solver import solve

    scene = build(scene_data(name, nx, ny))
    started = time.perf_counter()
    result = solve(scene, comm=MPI.COMM_SELF)
    elapsed = time.perf_counter() - started
    block, normal = result.summary.tangential, result.summary.normal
    np.save(traction_file, result.fields["traction_x"])
    row = {
        "time": elapsed,
        "shift": block.shift[0],
        "stick_area": block.stick_area,
        "contact_area": normal.contact_area,
        "max_pressure": normal.max_pressure,
        "iterations": block.iterations,
        "passes": block.coupling_passes,
    }
    print(json.dumps(row), flush=True)


def contact_input(name, nx, ny):
    """CONTACT's module-3 input of a case (see ``../shared/peers/contact/README.md``)."""
    case = CASES[name]
    size_x, size_y = case["blanket"]
    dx, dy = size_x / nx, size_y / ny
    b1, b3 = case["curvatures"]
    mu = case["mu"]
    if name == "cattaneo":
        materials = f"  {STEEL_NU}  {STEEL_NU}  {STEEL_G:.6f}  {STEEL_G:.6f}   POISS 1,2, GG 1,2"
        outer = 1
    else:
        materials = f"  0.0  {STEEL_NU}  1.0e12  {STEEL_G:.6f}   POISS 1,2, GG 1,2"
        outer = 30
    lines = [
        " 3  MODULE",
        "  201110     P-B-T-N-F-S",
        "  022020     L-D-C-M-Z-E",
        " 0001241   H-G-I-A-O-W-R",
        f"  9999  100  30  {outer}  {CONTACT_EPS:.1e}   MAXGS, MAXIN, MAXNR, MAXOUT, EPS",
        f"  {case['force']:.6f}  {-case['ratio']:.6f}  0.0  0.0   FN, FXREL, CETA, CPHI",
        f"  {mu}  {mu}   FSTAT, FKIN",
        materials,
        "    1   IPOTCN",
        f"  {nx}  {ny}  {-size_x / 2:.10f}  {-size_y / 2:.10f}  {dx:.12f}  {dy:.12f}",
        "    1    1   IBASE, IPLAN",
        f"  {b1:.12e}  0.0  {b3:.12e}  0.0  0.0  0.0   B1..B6",
        " 0  MODULE",
        "",
    ]
    return "\n".join(lines)


def read_mat(path, nx, ny):
    """CONTACT's ``.mat`` element table: the grid's ``PN``, ``PX`` (on its body 1), ``UX`` and
    ``IGS`` (0 exterior, 1 adhesion, 2 slip), shape ``(nx, ny)`` (ours)."""
    fields = {key: np.zeros(nx * ny) for key in ("pn", "px", "ux", "igs")}
    table = False
    with open(path) as handle:
        for line in handle:
            if line.startswith("%") and " IGS " in line:
                table = True
                continue
            if table and line.strip():
                values = line.split()
                index = int(values[0]) - 1
                fields["igs"][index] = float(values[1])
                fields["pn"][index] = float(values[4])
                fields["px"][index] = float(values[5])
                fields["ux"][index] = float(values[8])
    # CONTACT numbers x fastest: I = ix + (iy - 1) mx
    return {key: value.reshape(ny, nx).T for key, value in fields.items()}


def run_contact(binary, text, repeats, read):
    """CONTACT on the input ``text`` (``case.inp``), ``repeats`` times in a folder of its own:
    the median process time and ``read(folder)``, its outputs read before the folder goes (the
    steady-rolling benchmark runs CONTACT this way too)."""
    with tempfile.TemporaryDirectory() as folder:
        with open(os.path.join(folder, "case.inp"), "w") as handle:
            handle.write(text)
        times = []
        for _ in range(repeats):
            started = time.perf_counter()
            completed = subprocess.run(
                [binary, "2", "case"],
                cwd=folder,
                capture_output=True,
                text=True,
                env=harness.environment(),
                timeout=3600,
            )
            times.append(time.perf_counter() - started)
            if completed.returncode:
                raise RuntimeError(completed.stdout[-2000:] + completed.stderr[-2000:])
        return harness.median(times), read(folder)


def theirs(binary, name, nx, ny, repeats):
    """CONTACT on a case, ``repeats`` times: its answers and the median process time."""
    seconds, fields = run_contact(
        binary,
        contact_input(name, nx, ny),
        repeats,
        lambda folder: read_mat(os.path.join(folder, "case.0001.mat"), nx, ny),
    )
    area = CASES[name]["blanket"][0] / nx * CASES[name]["blanket"][1] / ny
    stick = fields["igs"] == 1
    return {
        "time": seconds,
        "shift": float(np.mean(-fields["ux"][stick])) if stick.any() else float("nan"),
        "stick_area": float(np.count_nonzero(stick) * area),
        "contact_area": float(np.count_nonzero(fields["igs"] >= 1) * area),
        "max_pressure": float(fields["pn"].max()),
        "traction_x": -fields["px"],
    }


def compare(binary, name, nx, ny, repeats):
    with tempfile.TemporaryDirectory() as folder:
        traction_file = os.path.join(folder, "q.npy")
        runs = []
        for _ in range(repeats):
            seconds, _, completed = harness.run(
                [
                    sys.executable,
                    os.path.abspath(__file__),
                    "--case",
                    name,
                    str(nx),
                    str(ny),
                    traction_file,
                ]
            )
            if completed.returncode:
                raise RuntimeError(completed.stderr[-2000:])
            row = json.loads(completed.stdout.strip().splitlines()[-1])
            runs.append((row, seconds))
        mine = runs[-1][0]
        traction = np.load(traction_file)
    peer = theirs(binary, name, nx, ny, repeats)
    difference = np.linalg.norm(peer.pop("traction_x") - traction) / np.linalg.norm(traction)
    return {
        "case": name,
        "grid": f"{nx} x {ny}",
        "ours_solve": harness.median([row["time"] for row, _ in runs]),
        "ours_process": harness.median([seconds for _, seconds in runs]),
        "contact_time": peer["time"],
        "shift": mine["shift"],
        "contact_shift": peer["shift"],
        "stick_area": mine["stick_area"],
        "contact_stick_area": peer["stick_area"],
        "contact_area": mine["contact_area"],
        "contact_contact_area": peer["contact_area"],
        "max_pressure": mine["max_pressure"],
        "contact_max_pressure": peer["max_pressure"],
        "traction_l2": float(difference),
        "iterations": mine["iterations"],
        "passes": mine["passes"],
    }


HEADERS = [
    "case",
    "grid",
    "contactpetsc solve / process (s)",
    "CONTACT (s)",
    "shift (µm): ours / CONTACT",
    "stick area (mm²): ours / CONTACT",
    "contact area (mm²): ours / CONTACT",
    "max pressure (MPa): ours / CONTACT",
    "traction L2 difference",
]


def table_row(row):
    return [
        row["case"],
        row["grid"],
        f"{row['ours_solve']:.2f} / {row['ours_process']:.2f}",
        f"{row['contact_time']:.2f}",
        f"{1e3 * row['shift']:.5g} / {1e3 * row['contact_shift']:.5g}",
        f"{row['stick_area']:.5g} / {row['contact_stick_area']:.5g}",
        f"{row['contact_area']:.5g} / {row['contact_contact_area']:.5g}",
        f"{row['max_pressure']:.5g} / {row['contact_max_pressure']:.5g}",
        f"{row['traction_l2']:.1e}",
    ]


def run_cases(doc, cases, ours, compare, title, headers, table_row):
    """A peer benchmark's command line: ``--case NAME NX NY FILE`` runs ``ours`` in this
    process; otherwise each case of ``cases`` (``{name: {"sizes": [(nx, ny), ...]}}``) up to
    ``--largest`` through ``compare(binary, name, nx, ny, repeats)``, a JSON line each, and the
    table (``table_row`` of each row under ``headers``)."""
    if len(sys.argv) > 1 and sys.argv[1] == "--case":
        ours(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5])
        return
    parser = harness.parser(doc)
    parser.add_argument("--contact", required=True, help="CONTACT's binary (contact_linux64_gf)")
    parser.add_argument("--largest", type=int, default=512, help="largest patches a side")
    args = parser.parse_args()
    harness.require_pinned()
    selected = [
        (name, nx, ny)
        for name, case in cases.items()
        for nx, ny in case["sizes"]
        if max(nx, ny) <= args.largest
    ]
    rows = []
    for name, nx, ny in harness.selected(selected, args.only):
        row = compare(os.path.abspath(args.contact), name, nx, ny, args.repeats)
        print(json.dumps(row), flush=True)
        rows.append(row)
    harness.write(args, title, doc, headers, [table_row(row) for row in rows], rows)


def main():
    run_cases(
        __doc__,
        CASES,
        ours,
        compare,
        "contactpetsc and CONTACT on shift problems (issue 26)",
        HEADERS,
        table_row,
    )


if __name__ == "__main__":
    main()
