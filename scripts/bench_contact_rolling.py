#!/usr/bin/env python
"""Side by side with CONTACT (Vollebregt; the field's reference for rolling) on issue 27's
steady rolling (acceptance 5): creep forces, stick areas and times, in one run.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/bench_contact_rolling.py \
        --contact PATH/bin/contact_linux64_gf [--repeats 3] [--largest 384] \
        [--markdown docs/bench_contact_rolling.md] [--json docs/bench_contact_rolling.json]

CONTACT is built from its public source with ``../shared/peers/contact/`` (a gfortran port; one
core, MKL and OpenMP threads 1).  Its steady-rolling solver is GDsteady (``G = 5``, the
parameters of its ``perfc_test`` cases; its default SteadyGS took 252 s at 256^2 here), its
tolerance EPS 1e-6 (relative, its default); contactpetsc's solver.rtol 1e-10 (the configs').
The cases:

* ``sphere``: configs/rolling_sphere.toml, two steel bodies (nu 0.25, G 84000 MPa), a sphere
  R 100 mm pressed by 1000 N rolling with creepage xi = 5e-4 (0.39 mu Fn, mu 0.3), on n x n
  patches of the 2 mm square: the same grid for both.
* ``roller``: configs/rolling_roller.toml, the paper's rigid roller crowned (R 50.8 mm, crown
  762 mm, 12.7 mm long, sharp ends) on a half-space with nu = 0.4999, 26.7 kN, xi = 1.5e-3
  (0.52 mu Fn); the blanket is the roller's footprint (3.2 x 12.7 mm): the same grid for both.
  The rigid roller is CONTACT's body 1 with G1 = 1e12 MPa; both keep the pressure's tangential
  displacement and leave the traction's normal one out (CONTACT's Johnson process, MAXOUT 1;
  ``coupling = "goodman"``: at nu = 0.4999 K is 5e-4 of a steel half-space's, and the config's
  ``"decoupled"`` moves the creep force by 0.08 %).
* ``carter``: Carter's plane case (CONTACT's guide case: G 82000 MPa, nu 0.28, R 500 mm,
  a = 1 mm, mu 0.3) under force control, Fx = 0.64 mu Fn: CONTACT in its 2-D mode (one row of
  elements 200 mm wide across the contact, a/h = 40), contactpetsc on
  configs/rolling_carter.toml (a rigid roller 40 half-widths long with sharp ends, nu = 0.4999,
  a/h = 40, in the middle: its line load there 0.88 of the mean, the sharp ends carry more).
  Not the same discrete problem: both against Carter's creepage mu (a - a')/R = 2.4e-4 and
  stick width 2 a' = 1.2 mm (the middle row's, for contactpetsc).

* ``coupled``: dissimilar bodies fully coupled, a steel sphere (R 100 mm, E 210 GPa, nu 0.3)
  rolling on aluminium (E 70 GPa, nu 0.33) at xi = 2e-4 under 1000 N, on n x n patches of the
  3 mm square: CONTACT's Panagiotopoulos process (MAXOUT 30) and ``coupling = "full"``: the
  pressure's tangential displacement in the slip, the traction's normal one in the gap.  The
  max pressure shows the coupling's effect on the normal side.

CONTACT prints the force on its body 1, ours is the one on body 2 (minus it); its creepage
``CKSI`` and ours agree in sign.  Compared: the creep force, the stick area (its adhesion
elements), the traction's L2 difference relative to ours (same grid), and the times: each run a
process of its own (median of the repeats); contactpetsc's solve time (``solve()``: the normal
and the rolling solve) and its whole process are both shown, CONTACT's process (its own timer
has no start-up to speak of).
"""

import json
import os
import sys
import tempfile
import time
import tomllib

import bench_contact
import harness
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONTACT_EPS = 1e-6
# GDsteady's parameters, as in CONTACT's perfc_test/tang_parall_1c.inp
GDSTEADY = "  1.0  0.05  1   1.000   0.000   1.000   1.000   0.900"
CASES = {
    "sphere": {"config": "rolling_sphere.toml", "sizes": [(96, 96), (192, 192), (384, 384)]},
    "roller": {
        "config": "rolling_roller.toml",
        "sizes": [(64, 128), (128, 256), (256, 512)],
        # CONTACT's Johnson process keeps the pressure's tangential displacement (K small but
        # not zero at nu 0.4999): the same problem
        "changes": {"friction.coupling": "goodman"},
    },
    "carter": {"config": "rolling_carter.toml", "sizes": [(120, 80)]},
    "coupled": {
        "config": "rolling_sphere.toml",
        "sizes": [(64, 64), (128, 128), (192, 192)],
        "changes": {
            "materials.body1": {"young_modulus": 210000.0, "poisson_ratio": 0.3},
            "materials.body2": {"young_modulus": 70000.0, "poisson_ratio": 0.33},
            "friction.coupling": "full",
            "rolling.creepage": [2e-4, 0.0],
            "blanket.size_x": 3.0,
            "blanket.size_y": 3.0,
        },
    },
}
# Carter's guide case in CONTACT's 2-D mode
CARTER = {"G": 82000.0, "nu": 0.28, "R": 500.0, "line_load": 178.90, "mu": 0.3, "ratio": 0.64}


def config(name):
    with open(os.path.join(ROOT, "configs", CASES[name]["config"]), "rb") as stream:
        data = tomllib.load(stream)
    for key, value in CASES[name].get("changes", {}).items():
        table, field = key.rsplit(".", 1)
        place = data
        for part in table.split("."):
            place = place.setdefault(part, {})
        place[field] = value
    return data


def scene_data(name, nx, ny):
    data = config(name)
    data["blanket"].update(patches_x=nx, patches_y=ny)
    data["solver"] = {"operator": "fft", "rtol": 1e-10}
    data["output"] = {"formats": ["summary"]}
    return data


def ours(name, nx, ny, traction_file):
    """One contactpetsc solve in this process; prints one JSON line, saves q_x (and, for
    Carter, the middle row's stick width)."""
    from mpi4py import MPI

    from contactpetsc.scene import scene_from_dict
    from contactpetsc.solver import solve

    scene = scene_from_dict(scene_data(name, nx, ny))
    started = time.perf_counter()
    result = solve(scene, comm=MPI.COMM_SELF)
    elapsed = time.perf_counter() - started
    block = result.summary.rolling
    np.save(traction_file, result.fields["traction_x"])
    stick = result.fields["stick"].reshape(nx, ny)[:, ny // 2] == 1.0
    row = {
        "time": elapsed,
        "rolling_time": block.time,
        "force": block.force,
        "creepage": block.creepage,
        "stick_area": block.stick_area,
        "max_pressure": result.summary.normal.max_pressure,
        "coupling_passes": block.coupling_passes,
        "middle_stick_width": float(np.count_nonzero(stick) * result.grid.patch_size_x),
        "iterations": block.iterations,
        "linear_iterations": block.linear_iterations,
    }
    print(json.dumps(row), flush=True)


def _grid_lines(nx, ny, size_x, size_y, b1, b3):
    dx, dy = size_x / nx, size_y / ny
    return [
        "    1   IPOTCN",
        f"  {nx}  {ny}  {-size_x / 2:.10f}  {-size_y / 2:.10f}  {dx:.12f}  {dy:.12f}",
        "    1    1   IBASE, IPLAN",
        f"  {b1:.12e}  0.0  {b3:.12e}  0.0  0.0  0.0   B1..B6",
    ]


def contact_input(name, nx, ny):
    """CONTACT's module-3 input of a case (``../shared/peers/contact/README.md``): steady rolling
    (T = 3) along +x, the normal force given; creepage control, or for Carter FX relative."""
    if name == "carter":
        return _carter_input(nx)
    data = config(name)
    blanket, materials = data["blanket"], data["materials"]
    size_x, size_y = blanket["size_x"], blanket["size_y"]
    geometry = data["geometry"]
    if geometry["type"] == "quadratic":
        b1, b3 = 0.5 / geometry["radius_x"], 0.5 / geometry["radius_y"]
    else:
        b1, b3 = 0.5 / geometry["radius"], 0.5 / geometry["crown_radius"]
    body2 = materials["body2"]
    g2 = body2["young_modulus"] / (2.0 * (1.0 + body2["poisson_ratio"]))
    if materials["body1"].get("rigid"):
        nu1, g1 = 0.0, 1.0e12
    else:
        body1 = materials["body1"]
        nu1 = body1["poisson_ratio"]
        g1 = body1["young_modulus"] / (2 * (1 + nu1))
    xi, eta = data["rolling"]["creepage"]
    mu = data["friction"]["coefficient"]
    # fully coupled: the Panagiotopoulos process (MAXOUT > 1); else Johnson's (one pass)
    dissimilar = abs((1 - 2 * nu1) / g1 - (1 - 2 * body2["poisson_ratio"]) / g2) > 1e-12 / g2
    coupled = data["friction"].get("coupling", "full") == "full" and dissimilar
    return _input(
        "203100",
        f"  {data['load']['normal_force']:.6f}  {xi:.8e}  {eta:.8e}  0.0   FN, CKSI, CETA, CPHI",
        mu,
        size_x / nx,
        f"  {nu1}  {body2['poisson_ratio']}  {g1:.6f}  {g2:.6f}   POISS 1,2, GG 1,2",
        _grid_lines(nx, ny, size_x, size_y, b1, b3),
        maxout=30 if coupled else 1,
    )


def _carter_input(nx):
    """Carter's plane case in CONTACT's 2-D mode: one row of elements 200 mm wide (its guide's
    advice), the line load times that width, FX = -0.64 mu FN on its body 1 (ours +0.64 on
    body 2), a/h = 40 over x in [-1.5, 1.5]."""
    case = CARTER
    width = 200.0
    load = case["line_load"] * width
    return _input(
        "203110",
        f"  {load:.6f}  {-case['ratio']:.6f}  0.0  0.0   FN, FXREL, CETA, CPHI",
        case["mu"],
        3.0 / nx,
        f"  {case['nu']}  {case['nu']}  {case['G']:.6f}  {case['G']:.6f}   POISS 1,2, GG 1,2",
        _grid_lines(nx, 1, 3.0, width, 0.5 / case["R"], 0.0),
    )


def _input(pbtnfs, load, mu, dq, materials, grid, maxout=1):
    return "\n".join(
        [
            " 3  MODULE",
            f"  {pbtnfs}     P-B-T-N-F-S",
            "  022020     L-D-C-M-Z-E",
            " 0501241   H-G-I-A-O-W-R",
            f"  9999  100  30  {maxout}  {CONTACT_EPS:.1e}   MAXGS, MAXIN, MAXNR, MAXOUT, EPS",
            GDSTEADY + "   FDECAY/BETATH/KDOWFB, D_IFC/LIN/CNS, D_SLP, POW_S",
            load,
            f"  {mu}  {mu}   FSTAT, FKIN",
            f"  0.0  {dq:.12f}  1000.0   CHI, DQ, VELOC",
            materials,
            *grid,
            " 0  MODULE",
            "",
        ]
    )


def read_creepage(path):
    """The creepage in CONTACT's ``.out``: ``CKSI`` of the kinematic constants (creepage
    control), or ``CREEP X`` of the total forces (found under force control)."""
    import re

    with open(path, errors="replace") as handle:
        lines = handle.read().splitlines()
    for k, line in enumerate(lines):
        header = re.split(r"\s{2,}", line.strip())
        for name in ("CKSI", "CREEP X"):
            if name in header:
                return float(lines[k + 1].split()[header.index(name)])
    return float("nan")


def theirs(binary, name, nx, ny, repeats):
    """CONTACT on a case, ``repeats`` times: its answers and the median process time."""
    rows = 1 if name == "carter" else ny

    def read(folder):
        fields = bench_contact.read_mat(os.path.join(folder, "case.0001.mat"), nx, rows)
        return fields, read_creepage(os.path.join(folder, "case.out"))

    seconds, (fields, creepage) = bench_contact.run_contact(
        binary, contact_input(name, nx, ny), repeats, read
    )
    if name == "carter":
        h = 3.0 / nx
        stick = fields["igs"][:, 0] == 1
        return {
            "time": seconds,
            "force": -float(np.sum(fields["px"]) * h),
            "creepage": creepage,
            "middle_stick_width": float(np.count_nonzero(stick) * h),
            "traction_x": None,
        }
    data = config(name)
    area = data["blanket"]["size_x"] / nx * data["blanket"]["size_y"] / ny
    return {
        "time": seconds,
        "force": -float(np.sum(fields["px"]) * area),
        "creepage": creepage,
        "stick_area": float(np.count_nonzero(fields["igs"] == 1) * area),
        "max_pressure": float(fields["pn"].max()),
        "traction_x": -fields["px"].ravel(),
    }


def compare(binary, name, nx, ny, repeats):
    with tempfile.TemporaryDirectory() as folder:
        traction_file = os.path.join(folder, "q.npy")
        runs = []
        for _ in range(repeats):
            seconds, _, completed = harness.run(
                [sys.executable, os.path.abspath(__file__), "--case", name, str(nx), str(ny)]
                + [traction_file]
            )
            if completed.returncode:
                raise RuntimeError(completed.stderr[-2000:])
            runs.append((json.loads(completed.stdout.strip().splitlines()[-1]), seconds))
        mine = runs[-1][0]
        traction = np.load(traction_file)
    peer = theirs(binary, name, nx, ny, repeats)
    peer_traction = peer.pop("traction_x")
    row = {
        "case": name,
        "grid": f"{nx} x {ny}" if name != "carter" else f"{nx} x {ny} / CONTACT {nx} x 1",
        "ours_solve": harness.median([run["time"] for run, _ in runs]),
        "ours_process": harness.median([seconds for _, seconds in runs]),
        "contact_time": peer["time"],
        "creepage": mine["creepage"][0],
        "contact_creepage": peer["creepage"],
        "iterations": mine["iterations"],
        "linear_iterations": mine["linear_iterations"],
    }
    if name == "carter":
        per_length = CARTER["line_load"]
        mu = CARTER["mu"]
        row.update(
            force=mine["force"][0] / (mu * 7156.0),
            contact_force=peer["force"] / (mu * per_length),
            stick=mine["middle_stick_width"],
            contact_stick=peer["middle_stick_width"],
            traction_l2=None,
        )
    else:
        traction = traction.ravel()
        difference = np.linalg.norm(peer_traction - traction) / np.linalg.norm(traction)
        row.update(
            force=mine["force"][0],
            contact_force=peer["force"],
            stick=mine["stick_area"],
            contact_stick=peer["stick_area"],
            max_pressure=mine["max_pressure"],
            contact_max_pressure=peer["max_pressure"],
            coupling_passes=mine["coupling_passes"],
            traction_l2=float(difference),
        )
    return row


HEADERS = [
    "case",
    "grid",
    "contactpetsc solve / process (s)",
    "CONTACT (s)",
    "creep force Fx (N; Carter: / mu Fn): ours / CONTACT",
    "creepage: ours / CONTACT",
    "stick area (mm²; Carter: middle width, mm): ours / CONTACT",
    "max pressure (MPa): ours / CONTACT",
    "traction L2 difference",
]


def table_row(row):
    return [
        row["case"],
        row["grid"],
        f"{row['ours_solve']:.2f} / {row['ours_process']:.2f}",
        f"{row['contact_time']:.2f}",
        f"{row['force']:.5g} / {row['contact_force']:.5g}",
        f"{row['creepage']:.5g} / {row['contact_creepage']:.5g}",
        f"{row['stick']:.5g} / {row['contact_stick']:.5g}",
        "-"
        if row.get("max_pressure") is None
        else f"{row['max_pressure']:.5g} / {row['contact_max_pressure']:.5g}",
        "-" if row["traction_l2"] is None else f"{row['traction_l2']:.1e}",
    ]


def main():
    bench_contact.run_cases(
        __doc__,
        CASES,
        ours,
        compare,
        "contactpetsc and CONTACT on steady rolling (issue 27)",
        HEADERS,
        table_row,
    )


if __name__ == "__main__":
    main()
