"""``contactpetsc sweep SCENE --set KEY=V1,V2,...``: the scene over a grid of parameter values."""

from .common import Printer

NAME = "sweep"
HELP = "solve a scene over a grid of parameter values"
# a sweep that wrote its files but some of whose runs failed (the files record them)
SWEEP_PARTIAL = 7


def add_arguments(parser):
    parser.add_argument("scene", help="scene file (TOML)")
    parser.add_argument(
        "--set",
        dest="settings",
        action="append",
        required=True,
        metavar="KEY=V1,V2,...",
        help="a scene field and its values (repeat for a grid), e.g. geometry.slope=0,0.003",
    )
    parser.add_argument("--output", help="folder of sweep.json/.md/.png (default output.directory)")
    parser.add_argument("--quiet", action="store_true", help="print errors only")


def run(args, comm):
    from ..studies import parse_setting, sweep, write_sweep

    settings = [parse_setting(text) for text in args.settings]
    say = Printer(comm, args.quiet)
    document, directory = sweep(
        args.scene, settings, comm, output_directory=args.output, progress=say
    )
    for path in write_sweep(document, directory, comm):
        say(f"  wrote {path}")
    failed = [run for run in document["runs"] if "error" in run]
    for run in failed:
        values = ", ".join(f"{key} = {value}" for key, value in run["values"].items())
        say(f"  failed: {values}: {run['error']}")
    if failed:
        say(
            f"contactpetsc sweep: {len(failed)} of {len(document['runs'])} runs failed (exit "
            f"{SWEEP_PARTIAL}: the files hold the runs that solved and the errors of the others)"
        )
        return SWEEP_PARTIAL
    return 0
