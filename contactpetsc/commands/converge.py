"""``contactpetsc converge SCENE``: the scene on refined blankets; observed orders, extrapolation,
GCI."""

from .common import Printer

NAME = "converge"
HELP = (
    "solve a scene on refined blankets: observed order, Richardson extrapolation and GCI of every "
    "quantity"
)


def add_arguments(parser):
    parser.add_argument("scene", help="scene file (TOML)")
    parser.add_argument(
        "--levels", type=int, default=3, help="number of grids (default 3, at least 3)"
    )
    parser.add_argument(
        "--ratio", type=float, default=2.0, help="refinement ratio between levels (default 2)"
    )
    parser.add_argument(
        "--axis", choices=("x", "y", "both"), default="both", help="refine along (default both)"
    )
    parser.add_argument(
        "--coarsest", help="patches of the coarsest level, NX or NXxNY (default the scene's)"
    )
    parser.add_argument(
        "--output", help="folder of convergence.json/.md/.png (default output.directory)"
    )
    parser.add_argument("--quiet", action="store_true", help="print errors only")


def run(args, comm):
    from .. import load_scene
    from ..errors import UsageError
    from ..studies import converge, write_study

    if args.levels < 3:
        raise UsageError(
            f"--levels must be at least 3 (an observed order needs three grids), got {args.levels}"
        )
    if not args.ratio > 1.0:
        raise UsageError(f"--ratio must be > 1, got {args.ratio:g}")
    say = Printer(comm, args.quiet)
    scene = load_scene(args.scene, comm=comm, output_directory=args.output)
    coarsest = _coarsest(args.coarsest) if args.coarsest else None
    document = converge(scene, comm, args.levels, args.ratio, args.axis, coarsest, progress=say)
    paths = write_study(document, scene.output.directory, comm)
    say(_study_table(document))
    for path in paths:
        say(f"  wrote {path}")
    return 0


def _coarsest(text):
    """``NX`` or ``NXxNY`` -> ``(nx, ny)``, or a UsageError."""
    from ..errors import UsageError

    parts = text.lower().split("x")
    try:
        counts = [int(part) for part in parts]
    except ValueError:
        counts = []
    if len(counts) not in (1, 2) or min(counts) < 2:
        raise UsageError(f"--coarsest must be NX or NXxNY with counts >= 2, got {text!r}")
    return (counts[0], counts[-1])


def _study_table(document):
    rows = []
    for name, entry in document["quantities"].items():
        if entry["observed_order"] is None:
            fitted = entry.get("least_squares")
            if fitted is not None:
                rows.append(
                    (
                        name,
                        f"{entry['values'][-1]:.8g} +- {fitted['uncertainty']:.2g} (least squares "
                        f"over all levels, {fitted['model']}: the triplets are not monotone)",
                    )
                )
                continue
            rows.append((name, f"{entry['values'][-1]:.8g} ({entry['reason']})"))
            continue
        rows.append(
            (
                name,
                f"{entry['values'][-1]:.8g}, order {entry['observed_order']:.2f}, extrapolated "
                f"{entry['extrapolated']:.8g}, GCI {entry['gci_fine']:.1e}",
            )
        )
    width = max((len(name) for name, _ in rows), default=0)
    return "\n".join(f"  {name:<{width}}  {value}" for name, value in rows)
