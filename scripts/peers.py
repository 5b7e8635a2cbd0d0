"""Run the peers a user would pick instead on the benchmark's Hertz problem.

Not part of contactpetsc: it runs in the peers' own environment (their
wheels pin other numpy versions), and ``bench_hertz.py`` calls it as a
subprocess on the same problem and grid, in the same run:

    BENCH_PYTHON peers.py --solver tamaas --n 256 --size 10.16 --radius-x 50.8 \\
        --radius-y 101.6 --force 88960 --modulus 230660 --tol 1e-10

prints one JSON line (wall time of set-up and solve, iterations, maximum
pressure, approach, contact area, load) and saves the pressure field to
``--out`` (.npy), against which the caller computes the errors with the
same exact solution as for contactpetsc.

* Tamaas (PyPI ``tamaas``): ``ModelFactory.registerNonPeriodic`` (the
  non-periodic Boussinesq operator) with ``PolonskyKeerRey``, load
  controlled; the rigid surface is ``-f``.
* ContactMechanics (PyPI ``contactmechanics``): ``FreeFFTElasticHalfSpace``
  with its ``constrained_conjugate_gradients`` (Polonsky & Keer), load
  controlled, ``pentol`` as the tolerance.

Both use point-collocation kernels on the grid's points; one thread each
(OMP_NUM_THREADS=1 is set by the caller).
"""

import argparse
import json
import sys
import time

import harness
import numpy as np


def run_tamaas(args, x, y, gap):
    import tamaas as tm

    tm.set_log_level(tm.LogLevel.error)
    started = time.perf_counter()
    model = tm.ModelFactory.createModel(
        tm.model_type.basic_2d, [args.size, args.size], [args.n, args.n]
    )
    model.E, model.nu = args.modulus, 0.0  # E* = E / (1 - nu^2)
    tm.ModelFactory.registerNonPeriodic(model, "boussinesq")
    surface = -gap
    solver = tm.PolonskyKeerRey(model, surface, args.tol)
    solver.setIntegralOperator("boussinesq")
    solver.setMaxIterations(100000)
    set_up = time.perf_counter()
    solver.solve(args.force / (args.size * args.size))
    solved = time.perf_counter()
    pressure = np.array(model.traction, copy=True).reshape(args.n, args.n)
    displacement = np.array(model.displacement, copy=True).reshape(args.n, args.n)
    contact = pressure > 0
    approach = float(np.mean((displacement + gap)[contact]))
    return pressure, approach, set_up - started, solved - set_up, None


def run_contactmechanics(args, x, y, gap):
    from ContactMechanics import FreeFFTElasticHalfSpace
    from ContactMechanics.Optimization.ConstrainedConjugateGradients import (
        constrained_conjugate_gradients,
    )
    from SurfaceTopography import Topography

    started = time.perf_counter()
    substrate = FreeFFTElasticHalfSpace((args.n, args.n), args.modulus, (args.size, args.size))
    topography = Topography(-gap, physical_sizes=(args.size, args.size))
    set_up = time.perf_counter()
    scale = float(np.max(gap))
    outcome = constrained_conjugate_gradients(
        substrate, topography, external_force=args.force, pentol=args.tol * scale, maxiter=100000
    )
    solved = time.perf_counter()
    area = (args.size / args.n) ** 2
    forces = np.asarray(outcome.jac)
    pressure = -forces / area if forces.sum() < 0 else forces / area
    pressure = pressure[: args.n, : args.n]
    approach = float(outcome.offset)
    return pressure, abs(approach), set_up - started, solved - set_up, int(outcome.nit)


def main(argv=None):
    harness.require_pinned()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--solver", choices=("tamaas", "contactmechanics"), required=True)
    parser.add_argument("--n", type=int, required=True)
    parser.add_argument("--size", type=float, required=True)
    parser.add_argument("--radius-x", type=float, required=True)
    parser.add_argument("--radius-y", type=float, required=True)
    parser.add_argument("--force", type=float, required=True)
    parser.add_argument("--modulus", type=float, required=True, help="contact modulus E*, MPa")
    parser.add_argument("--tol", type=float, default=1e-10)
    parser.add_argument("--out", required=True, help="where to save the pressure field (.npy)")
    args = parser.parse_args(argv)
    spacing = args.size / args.n
    x = (np.arange(args.n) + 0.5 - 0.5 * args.n) * spacing
    gap = x[:, None] ** 2 / (2 * args.radius_x) + x[None, :] ** 2 / (2 * args.radius_y)
    runner = run_tamaas if args.solver == "tamaas" else run_contactmechanics
    pressure, approach, set_up, solve, iterations = runner(args, x, x, gap)
    print(
        json.dumps(
            {
                "solver": args.solver,
                "n": args.n,
                "setup": set_up,
                "solve": solve,
                "time": set_up + solve,
                "iterations": iterations,
                "max_pressure": float(pressure.max()),
                "approach": approach,
                "contact_area": float(np.count_nonzero(pressure > 0) * spacing**2),
                "load": float(pressure.sum() * spacing**2),
            }
        )
    )
    np.save(args.out, pressure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
