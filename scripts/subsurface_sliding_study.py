"""The surface maximum of the von Mises stress under a sliding sphere against refinement (issue 13,
acceptance 3).

Above mu = 0.3 the exact field of the Hertz pressure with the shear mu p along
+x (Hamilton 1983) has its largest von Mises stress on the surface at the
trailing edge x = -a, as the limit r -> a of a cusp: the volume's largest
sample (at patch centres) approaches it like the square root of the patch
size.  This study solves the sliding sphere of ``tests/test_subsurface.py``
(steel on steel, so the pressure is Hertz's; blanket 2.9 a wide) on finer
blankets, computes the surface layer (and one at 0.001 a) and prints the
largest von Mises sample and its location against

* the limit: the exact field (:func:`contactpetsc.reference.hertz_traction_stress`)
  at x = -a (1 - eps) for eps = 1e-3 .. 1e-5, extrapolated in sqrt(eps)
  (:func:`contactpetsc.reference.sliding_sphere_edge_von_mises`), and
* the exact field at the sample point found.

    python scripts/subsurface_sliding_study.py [--mu 0.4] [--sizes 255 511 1023 2047] [--markdown
    FILE]

One rank, threads pinned (``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1``).
"""

import argparse
import os
import time

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EPSILONS = (1e-3, 1e-4, 1e-5)


def exact_von_mises(x, y, a, p0, mu, angles=256):
    """The exact field's von Mises stress on the surface at (x, y), inside the contact."""
    from contactpetsc.reference import hertz_traction_stress
    from contactpetsc.subsurface.derived import von_mises

    return float(von_mises(hertz_traction_stress(x, y, 0.0, a, p0, mu, 0.3, angles=angles)))


def case(n, mu):
    from mpi4py import MPI

    from contactpetsc.builders import STEEL, build, hertz
    from contactpetsc.materials import Material, contact_modulus
    from contactpetsc.reference import hertz_elliptic
    from contactpetsc.solver import solve

    steel = Material(STEEL["young_modulus"], STEEL["poisson_ratio"])
    radius, force = 20.0, 2000.0
    exact = hertz_elliptic(0.5 / radius, 0.5 / radius, force, contact_modulus(steel, steel))
    a, p0 = exact.semi_axis_x, exact.max_pressure
    data = hertz(
        n,
        size=2.9 * a,
        radius_x=radius,
        radius_y=radius,
        force=force,
        body1=STEEL,
        body2=STEEL,
        solver={"operator": "fft"},
        friction={"coefficient": mu, "compare_frictionless": False},
    )
    data["subsurface"] = {"depth": 0.001 * a, "layers": 2, "fields": ["von_mises"]}
    started = time.perf_counter()
    result = solve(build(data), comm=MPI.COMM_SELF)
    found = result.summary.subsurface.maxima["von_mises"]
    elapsed = time.perf_counter() - started
    x, y, z = found.location
    # the exact field at the sample (the quadrature is about points inside the contact)
    here = exact_von_mises(x, y, a, p0, mu) if z == 0.0 and x * x + y * y < a * a else float("nan")
    return {
        "n": n,
        "a_over_h": n / 2.9,
        "a": a,
        "p0": p0,
        "value": found.value / p0,
        "x": x / a,
        "y": y / a,
        "z": z / a,
        "exact_here": here / p0,
        "time": elapsed,
    }


def main():
    harness.require_pinned()
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--mu", type=float, default=0.4)
    parser.add_argument("--sizes", type=int, nargs="+", default=[255, 511, 1023, 2047])
    parser.add_argument("--markdown")
    args = parser.parse_args()
    rows = [case(n, args.mu) for n in args.sizes]
    a, p0 = rows[0]["a"], rows[0]["p0"]
    from contactpetsc.reference import sliding_sphere_edge_von_mises

    limit, values = sliding_sphere_edge_von_mises(a, p0, args.mu, 0.3, EPSILONS)
    limit, values = limit / p0, [value / p0 for value in values]
    finer = sliding_sphere_edge_von_mises(a, p0, args.mu, 0.3, EPSILONS, angles=1024)[0] / p0
    lines = [
        "# The sliding sphere's surface maximum against refinement",
        "",
        "`OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python scripts/subsurface_sliding_study.py "
        + f"--mu {args.mu:g} --sizes {' '.join(str(n) for n in args.sizes)}` (one rank; the "
        "blanket 2.9 a wide, steel on steel, sliding along +x; layers at z = 0 and 0.001 a). "
        "Background: "
        '`docs/subsurface.md`, "Checks".',
        "",
        f"mu = {args.mu:g}: exact von Mises at x = -a (1 - eps), eps = "
        + ", ".join(f"{eps:g}: {value:.5f} p0" for eps, value in zip(EPSILONS, values, strict=True))
        + f"; limit (extrapolated in sqrt(eps)) {limit:.5f} p0 ({finer:.5f} p0 with 1024 angles)",
        "",
        "| n | a / h | largest sample / p0 | location (x, y, z) / a | vs the limit | exact field "
        "there / p0 | vs the field there | solve + layers s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['n']} | {row['a_over_h']:.0f} | {row['value']:.5f} | ({row['x']:.4f}, "
            f"{row['y']:.4f}, {row['z']:.4f}) | {100 * (row['value'] / limit - 1):+.2f} % | "
            f"{row['exact_here']:.5f} | {100 * (row['value'] / row['exact_here'] - 1):+.2f} % | "
            f"{row['time']:.1f} |"
        )
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.markdown:
        with open(args.markdown, "w") as handle:
            handle.write(text)
    print(text)


if __name__ == "__main__":
    main()
