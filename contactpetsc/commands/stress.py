"""``contactpetsc stress``: the numerical-stability suite (:mod:`contactpetsc.studies.stress`), each
case against an exact solution or a solve on another route; exit 1 if any case fails."""

from .common import one_process, report

NAME = "stress"
HELP = "run the numerical-stability suite (each case against an exact solution or another route)"


def add_arguments(parser):
    parser.add_argument("--reduced", action="store_true", help="the test suite's subset (seconds)")
    parser.add_argument("--markdown", help="write the tables here (docs/stability.md)")


def run(args, comm):
    from ..studies import stress

    one_process(comm, "stress", "runs on one process (its two-rank cases start mpiexec themselves)")
    rows = stress.run_all(args.reduced, report=report)
    conditions = stress.condition_numbers((8, 16, 32) if args.reduced else (8, 16, 32, 48, 64))
    for row in conditions:
        report(
            f"cond n = {row['n']:3d}: {row['condition']:.3g}, p0 error "
            f"{row['error_max_pressure']:.2e}"
        )
    if args.markdown:
        with open(args.markdown, "w") as stream:
            stream.write(stress.markdown(rows, conditions, args.reduced))
        report(f"wrote {args.markdown}")
    report(stress.tally_line(rows))
    return 1 if stress.tally(rows)[2] else 0
