"""``contactpetsc compare``: solve the scenes of ``configs/`` and save their summaries, or compare
them with saved ones (:mod:`contactpetsc.studies.compare`; ``.ci/run`` compares the two stacks with
it)."""

import json

from ..errors import UsageError
from .common import one_process, report

NAME = "compare"
HELP = "solve configs/*.toml on this process and save or compare their summaries"


def add_arguments(parser):
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--save", help="write the flattened summaries to this JSON file")
    action.add_argument("--against", help="compare with the summaries saved in this JSON file")
    parser.add_argument(
        "--configs", default="configs/*.toml", help="scene files (default configs/*.toml)"
    )
    parser.add_argument(
        "--rtol", type=float, default=1e-12, help="relative tolerance (default 1e-12)"
    )
    parser.add_argument(
        "--floor",
        type=float,
        default=1e-12,
        help="values below this in magnitude on both sides are round-off and match",
    )


def run(args, comm):
    from ..studies.compare import compare, solve_configs

    one_process(
        comm,
        "compare",
        "solves on one process (the numbers must not depend on the rank count; tests/mpi checks "
        "that)",
    )
    saved = None
    if args.against:
        try:
            with open(args.against) as stream:
                saved = json.load(stream)
        except (OSError, ValueError) as error:
            raise UsageError(
                f"--against {args.against}: cannot read saved summaries: {error}"
            ) from None
    current = solve_configs(args.configs, report)
    if not current:
        raise UsageError(f"--configs {args.configs!r} matches no scene file")
    if args.save:
        with open(args.save, "w") as stream:
            json.dump(current, stream, indent=1, sort_keys=True)
        report(f"saved {len(current)} summaries to {args.save}")
        return 0
    mismatches = compare(saved, current, args.rtol, args.floor, report)
    report(f"{mismatches} mismatches (rtol {args.rtol:g}, floor {args.floor:g})")
    return 1 if mismatches else 0
