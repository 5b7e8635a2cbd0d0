"""Command line: ``contactpetsc run SCENE`` and ``contactpetsc info``.

Arguments that the command line does not know and that start with ``-`` are
PETSc options (``-cs_ksp_monitor``, ``-cs_ksp_type fgmres``, ...); PETSc is
initialised with them before anything else imports it.  Errors become one
message and an exit code; progress and the summary are printed on rank 0.
"""
import argparse
import json
import signal
import sys
import time
import traceback
import warnings

from .errors import EnvironmentCheckError

EXIT_INTERRUPTED = 130
# a sweep that wrote its files but some of whose runs failed (the files record them)
SWEEP_PARTIAL = 7
# how long ranks wait for each other in the error handler before aborting
ERROR_AGREEMENT_SECONDS = 15.0
# ... and after an interrupt, which reaches every rank at once (mpiexec forwards it): a rank that it found
# inside a collective waits there for the others, which handled it, for ever; and Open MPI's mpiexec sends
# SIGKILL one second after its SIGTERM (odls_base_sigkill_timeout), so the message must come before that
INTERRUPT_AGREEMENT_SECONDS = 0.5


def _parser():
    parser = argparse.ArgumentParser(
        prog="contactpetsc", allow_abbrev=False,
        description="Non-Hertzian elastic contact (units: mm, N, MPa).",
        epilog="Unrecognised options starting with '-' are passed to PETSc, "
               "e.g. -cs_ksp_monitor or -cs_ksp_type fgmres.")
    from ._version import __version__

    parser.add_argument("--version", action="version", version=f"contactpetsc {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="solve a scene and write its outputs", allow_abbrev=False)
    run.add_argument("scene", help="scene file (TOML)")
    run.add_argument("--output", help="output folder (overrides output.directory)")
    noise = run.add_mutually_exclusive_group()
    noise.add_argument("--quiet", action="store_true", help="print errors only")
    noise.add_argument("--verbose", action="store_true", help="print KSP details per step")
    study = commands.add_parser("converge", help="solve a scene on refined blankets: observed order, "
                                                 "Richardson extrapolation and GCI of every quantity",
                                allow_abbrev=False)
    study.add_argument("scene", help="scene file (TOML)")
    study.add_argument("--levels", type=int, default=3, help="number of grids (default 3, at least 3)")
    study.add_argument("--ratio", type=float, default=2.0, help="refinement ratio between levels (default 2)")
    study.add_argument("--axis", choices=("x", "y", "both"), default="both", help="refine along (default both)")
    study.add_argument("--coarsest", help="patches of the coarsest level, NX or NXxNY (default the scene's)")
    study.add_argument("--output", help="folder of convergence.json/.md/.png (default output.directory)")
    study.add_argument("--quiet", action="store_true", help="print errors only")
    sweep = commands.add_parser("sweep", help="solve a scene over a grid of parameter values", allow_abbrev=False)
    sweep.add_argument("scene", help="scene file (TOML)")
    sweep.add_argument("--set", dest="settings", action="append", required=True, metavar="KEY=V1,V2,...",
                       help="a scene field and its values (repeat for a grid), e.g. geometry.slope=0,0.003")
    sweep.add_argument("--output", help="folder of sweep.json/.md/.png (default output.directory)")
    sweep.add_argument("--quiet", action="store_true", help="print errors only")
    info = commands.add_parser("info", help="report versions and check the MPI set-up")
    info.add_argument("--json", action="store_true", help="print the report as JSON")
    return parser


def _split_petsc_options(argv):
    """Split ``argv`` into the command line's own arguments and PETSc's.

    PETSc options and their values go after the scene file.
    """
    return _parser().parse_known_args(argv)


class _Printer:
    """Rank-0 output with the chosen verbosity."""

    def __init__(self, comm, quiet=False, verbose=False):
        self.enabled = comm.Get_rank() == 0 and not quiet
        self.verbose = verbose
        # a mirror-reduced solve counts the patches of the part it solves: the step lines say which part
        self.reduced = ""

    def __call__(self, text=""):
        if self.enabled:
            print(text, flush=True)

    def step(self, record):
        """One line per iteration record: every one with --verbose, else the first ten, every tenth and the last."""
        if not self.enabled:
            return
        if not (self.verbose or record.iteration <= 10 or record.iteration % 10 == 0 or record.converged):
            return
        line = (f"  step {record.iteration:3d}  contact {record.contact_patches:9d}{self.reduced}  left {record.left:7d}  "
                f"entered {record.entered:6d}  residual {record.residual:.2e}  "
                f"approach {record.approach:.9g} mm  {record.wall_time:7.2f} s")
        counters = record.counters if self.verbose else {k: v for k, v in record.counters.items()
                                                          if k.endswith("_iterations")}
        line += "".join(f"  {name.replace('_iterations', '')} {_counter(value)}" for name, value in counters.items())
        print(line, flush=True)


def _counter(value):
    return f"{value:.3e}" if isinstance(value, float) else str(value)


def _subsurface_rows(subsurface):
    if not subsurface:
        return []
    rows = []
    for name, entry in subsurface["maxima"].items():
        x, y, z = entry["location"]
        label = "min hydrostatic" if name == "hydrostatic" else f"max {name.replace('_', ' ')}"
        rows.append((label, f"{entry['value']:.6g} MPa at ({x:.4g}, {y:.4g}) mm, depth {z:.4g} mm (body "
                            f"{subsurface['body']})"))
    rows.append(("subsurface", f"{subsurface['layers']} layers to {subsurface['depths'][-1]:.4g} mm in "
                               f"{subsurface['time']:.3f} s ({subsurface['time_per_layer']:.3f} s a layer)"))
    return rows


def _l2_text(error):
    if error is None:
        return "L2 pressure error undefined (no patch centre inside the exact contact)"
    return f"L2 pressure error {error:.2e}"


def _summary_table(summary):
    rows = [
        ("max pressure", f"{summary['max_pressure']:.6g} MPa at "
                         f"({summary['max_pressure_location'][0]:.4g}, {summary['max_pressure_location'][1]:.4g}) mm"),
        ("approach", f"{summary['approach']:.6g} mm"),
        ("total load", f"{summary['total_load']:.6g} N (relative error {summary['load_error']:.1e})"),
        ("contact area", f"{summary['contact_area']:.6g} mm^2 ({summary['contact_patches']} patches)"),
        ("semi-axes x, y", f"{summary['semi_axis_x']:.5g}, {summary['semi_axis_y']:.5g} mm (patches in contact)"),
        ("complementarity", f"penetration {summary['relative_penetration']:.1e}, "
                            f"p*gap {summary['relative_complementarity']:.1e} (relative)"),
        ("iterations", f"{summary['iterations']} {summary['method']} iterations, "
                       + (f"{summary['ksp_iterations']} KSP iterations, " if summary["ksp_iterations"] else "")
                       + f"{summary['matvecs']} matvecs, {summary['preconditioner_applications']} preconditioner "
                         f"applications"),
        ("wall time", f"{summary['wall_time']:.3f} s (set-up {summary['setup_time']:.3f} s, "
                      f"solve {summary['solve_time']:.3f} s) on {summary['mpi_ranks']} rank(s)"),
    ]
    boundary = summary.get("contact_boundary")
    if boundary:
        text = ", ".join("-" if value is None else f"{value:.5g}"
                         for value in (boundary["semi_axis_x"], boundary["semi_axis_y"]))
        text = f"half-extents x, y {text} mm"
        if boundary.get("ellipse"):
            ellipse = boundary["ellipse"]
            text += (f"; ellipse {ellipse['semi_axis_x']:.5g}, {ellipse['semi_axis_y']:.5g} mm "
                     f"(rms residual {ellipse['rms_residual']:.1e})")
        rows.append(("boundary fit", text))
    intensity = summary.get("stress_intensity")
    if intensity:
        rows.append(("edge K max", f"{intensity['max_lower']:.6g} at y = -l, {intensity['max_upper']:.6g} at y = +l "
                                   f"({intensity['units']})"))
        for end, label in (("lower", "-l"), ("upper", "+l")):
            middle = (intensity.get("extrapolated") or {}).get(f"middle_{end}")
            if middle:
                order = middle["observed_order_of_k"]
                order = "-" if order is None else f"{order:.2f}"
                rows.append((f"K extrap. y = {label}",
                             f"{middle['value']:.6g} +- {middle['error_estimate']:.2g} at the middle of the end "
                             f"(order of K {order}{'' if middle['asymptotic'] else ', not in the asymptotic range'})"))
    slope = summary.get("critical_slope")
    if slope:
        rows.append(("critical slope", f"{slope['value']:.6g} (bracket {slope['bracket'][0]:.6g} .. "
                                       f"{slope['bracket'][1]:.6g}, {len(slope['trials'])} solves)"))
    rows += _subsurface_rows(summary.get("subsurface"))
    reference = summary.get("reference")
    if reference:
        rows.append(("vs Hertz", f"p0 {reference['max_pressure']:.6g} MPa (error {reference['error_max_pressure']:.2e}), "
                                 f"delta {reference['approach']:.6g} mm (error {reference['error_approach']:.2e}), "
                                 f"area error {reference['error_contact_area']:.2e}, "
                                 + _l2_text(reference["error_pressure_l2"])))
        if "error_boundary_semi_axis_x" in reference:
            rows.append(("fit vs Hertz",
                         f"x {reference['semi_axis_x']:.5g} mm (error {reference['error_boundary_semi_axis_x']:.2e}), "
                         f"y {reference['semi_axis_y']:.5g} mm (error {reference['error_boundary_semi_axis_y']:.2e})"))
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"  {name:<{width}}  {value}" for name, value in rows)


def _run(args, comm):
    from . import load_scene, write_result
    from .plan import make_plan

    say = _Printer(comm, args.quiet, args.verbose)
    scene = load_scene(args.scene, comm=comm, output_directory=args.output)
    plan = make_plan(scene, comm)
    _check_command_line_options(args.petsc_args, plan)
    grid = scene.grid
    say(f"contactpetsc: {scene.title}: {grid.nx} x {grid.ny} patches of "
        f"{grid.patch_size_x:.4g} x {grid.patch_size_y:.4g} mm, operator {plan.operator}, method "
        f"{plan.method}, {comm.Get_size()} rank(s)")
    if plan.symmetry:
        say.reduced = " (quarter)" if len(plan.symmetry) == 2 else " (half)"
        say(f"  solved on the {say.reduced.strip(' ()')} of the blanket that its mirror symmetry in "
            f"{' and '.join(plan.symmetry)} leaves: the step lines count that part's patches")
    if args.verbose:
        for name, entry in plan.summary().as_dict().items():
            if name != "skipped":
                say(f"  plan: {name} {entry['choice']} ({entry['reason']})")
        for skipped in plan.skipped:
            say(f"  plan: skipped {skipped}")
    result = _solved(scene, comm, say, plan)
    paths = write_result(result, progress=say)
    say(_summary_table(result.summary.as_dict()))
    for warning in result.summary.warnings:
        say(f"  warning: {warning}")
    for path in paths:
        say(f"  wrote {path}")
    return 0


def _solved(scene, comm, say, plan):
    """The solve; when its contact reaches the blanket's edge (or is under-resolved with
    ``solver.on_underresolved = "error"``), summary.json records it before the error."""
    import dataclasses

    from . import solve, write_result
    from .errors import BlanketTooSmallError, UnderResolvedError

    try:
        return solve(scene, comm=comm, monitor=say.step, progress=say, plan=plan)
    except (BlanketTooSmallError, UnderResolvedError) as error:
        if error.result is not None and "summary" in scene.output.formats:
            for path in write_result(error.result, dataclasses.replace(scene.output, formats=("summary",))):
                say(f"  wrote {path} (with the error)")
        raise


def _coarsest(text):
    """``NX`` or ``NXxNY`` -> ``(nx, ny)``, or a UsageError."""
    from .errors import UsageError

    parts = text.lower().split("x")
    try:
        counts = [int(part) for part in parts]
    except ValueError:
        counts = []
    if len(counts) not in (1, 2) or min(counts) < 2:
        raise UsageError(f"--coarsest must be NX or NXxNY with counts >= 2, got {text!r}")
    return (counts[0], counts[-1])


def _check_command_line_options(petsc_args, plan):
    """Before the solve: a ``--flag`` is not ours nor PETSc's; ``-cs_`` options need a KSP to read them."""
    from .errors import UsageError

    flags = [arg for arg in petsc_args if arg.startswith("--")]
    if flags:
        raise UsageError(f"unknown option {flags[0]} (see contactpetsc run --help; PETSc options start with one "
                         f"dash)")
    contact = [arg for arg in petsc_args if arg.startswith("-cs_")]
    if contact and plan.method != "active-set":
        raise UsageError(f"{contact[0]}: the -cs_ options configure the contact KSP of the active-set method, and "
                         f"this scene is solved by '{plan.method}', which has none (set solver.method = "
                         f"'active-set' to use them)")


def _converge(args, comm):
    from . import load_scene
    from .errors import UsageError
    from .studies import converge, write_study

    if args.levels < 3:
        raise UsageError(f"--levels must be at least 3 (an observed order needs three grids), got {args.levels}")
    if not args.ratio > 1.0:
        raise UsageError(f"--ratio must be > 1, got {args.ratio:g}")
    say = _Printer(comm, args.quiet)
    scene = load_scene(args.scene, comm=comm, output_directory=args.output)
    coarsest = _coarsest(args.coarsest) if args.coarsest else None
    document = converge(scene, comm, args.levels, args.ratio, args.axis, coarsest, progress=say)
    paths = write_study(document, scene.output.directory, comm)
    say(_study_table(document))
    for path in paths:
        say(f"  wrote {path}")
    return 0


def _sweep(args, comm):
    from .studies import parse_setting, sweep, write_sweep

    settings = [parse_setting(text) for text in args.settings]
    say = _Printer(comm, args.quiet)
    document, directory = sweep(args.scene, settings, comm, output_directory=args.output, progress=say)
    for path in write_sweep(document, directory, comm):
        say(f"  wrote {path}")
    failed = [run for run in document["runs"] if "error" in run]
    for run in failed:
        values = ", ".join(f"{key} = {value}" for key, value in run["values"].items())
        say(f"  failed: {values}: {run['error']}")
    if failed:
        say(f"contactpetsc sweep: {len(failed)} of {len(document['runs'])} runs failed (exit {SWEEP_PARTIAL}: the "
            f"files hold the runs that solved and the errors of the others)")
        return SWEEP_PARTIAL
    return 0


def _study_table(document):
    rows = []
    for name, entry in document["quantities"].items():
        if entry["observed_order"] is None:
            fitted = entry.get("least_squares")
            if fitted is not None:
                rows.append((name, f"{entry['values'][-1]:.8g} +- {fitted['uncertainty']:.2g} (least squares over "
                                   f"all levels, {fitted['model']}: the triplets are not monotone)"))
                continue
            rows.append((name, f"{entry['values'][-1]:.8g} ({entry['reason']})"))
            continue
        rows.append((name, f"{entry['values'][-1]:.8g}, order {entry['observed_order']:.2f}, extrapolated "
                           f"{entry['extrapolated']:.8g}, GCI {entry['gci_fine']:.1e}"))
    width = max((len(name) for name, _ in rows), default=0)
    return "\n".join(f"  {name:<{width}}  {value}" for name, value in rows)


def _info(args, comm):
    from .envcheck import check_environment, environment_report

    try:
        report = check_environment()
        ok = True
    except Exception as error:  # report what we can, then fail
        report = environment_report()
        report["error"] = str(error)
        ok = False
    if comm.Get_rank() == 0:
        if args.json:
            print(json.dumps(report, indent=2))
        else:
            for key, value in report.items():
                print(f"{key:22s} {value}")
            print("environment check: " + ("ok (one MPI library)" if ok else "FAILED"))
    return 0 if ok else EnvironmentCheckError.exit_code


def _agree_and_exit(comm, code, message, trace=None, label="error", seconds=ERROR_AGREEMENT_SECONDS):
    """Exit cleanly if every rank failed within ``seconds``, abort the job otherwise (never hang)."""
    request = comm.Ibarrier()
    deadline = time.monotonic() + seconds
    while not request.Test():
        if time.monotonic() > deadline:
            sys.stderr.write(f"contactpetsc: {label} on rank {comm.Get_rank()}: {message}\n")
            if trace:
                sys.stderr.write(trace)
            sys.stderr.flush()
            comm.Abort(code)
        time.sleep(0.01)
    if comm.Get_rank() == 0:
        if trace:
            sys.stderr.write(trace)
        sys.stderr.write(f"contactpetsc: {label}: {message}\n")
        sys.stderr.flush()
    # no rank exits before rank 0 has written: MPICH's launcher answers a rank's non-zero exit by killing the
    # others, which took rank 0's message with it now and then (an interrupted 2-rank run with an empty stderr)
    written = comm.Ibarrier()
    deadline = time.monotonic() + seconds
    while not written.Test() and time.monotonic() < deadline:
        time.sleep(0.01)
    return code


# the signals received (a PETSc callback that the interrupt stops reports it as its own error)
INTERRUPTS = []


def _interrupted(signum, frame):
    name = signal.Signals(signum).name
    INTERRUPTS.append(name)
    raise KeyboardInterrupt(f"interrupted ({name})")


def _stopped(comm):
    """Exit 130 with a message: cleanly when every rank was interrupted, else (a rank that the signal reached
    inside a collective waits there) the job is aborted, never left hanging."""
    return _agree_and_exit(comm, EXIT_INTERRUPTED, "stopped; no half-written output is left (the files of a "
                           "run are moved into the output folder when all are complete)",
                           label=f"interrupted ({', '.join(dict.fromkeys(INTERRUPTS)) or 'SIGINT'})",
                           seconds=INTERRUPT_AGREEMENT_SECONDS)


def _two_mpis_linked():
    """Whether the components link two MPIs (reported): checked before anything is loaded, since such a
    process may crash in PETSc's initialisation."""
    from .envcheck import component_mpi, linked_check

    linked = component_mpi()
    message = linked_check(linked)
    if message:
        for key, value in linked.items():
            print(f"{key:22s} {value}")
        sys.stderr.write(f"contactpetsc: environment check FAILED: {message}\n")
    return message is not None


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args, petsc_args = _split_petsc_options(argv)
    args.petsc_args = petsc_args
    if args.command == "info" and _two_mpis_linked():
        return EnvironmentCheckError.exit_code
    try:
        import petsc4py

        petsc4py.init([sys.argv[0]] + petsc_args)
        from mpi4py import MPI
    except Exception as error:  # a broken stack (another numpy's ABI, a missing library): no MPI to agree over
        sys.stderr.write(f"contactpetsc: the PETSc stack does not load in {sys.prefix}: "
                         f"{type(error).__name__}: {error}; rebuild it with scripts/with-env "
                         f"(README, 'Installation')\n")
        return EnvironmentCheckError.exit_code

    from .errors import ContactPetscError, ContactWarning

    # the summary's warnings are printed once, at the end: not also as Python warnings with a source path
    warnings.simplefilter("ignore", ContactWarning)
    comm = MPI.COMM_WORLD
    # Ctrl-C and a batch system's kill stop every rank (mpiexec forwards them) with a message
    signal.signal(signal.SIGINT, _interrupted)
    signal.signal(signal.SIGTERM, _interrupted)
    try:
        if args.command == "run":
            return _run(args, comm)
        if args.command == "converge":
            return _converge(args, comm)
        if args.command == "sweep":
            return _sweep(args, comm)
        return _info(args, comm)
    except ContactPetscError as error:
        return _agree_and_exit(comm, error.exit_code, str(error))
    except KeyboardInterrupt:
        return _stopped(comm)
    except Exception as error:  # a bug: show where, and never leave ranks hanging
        if INTERRUPTS:  # the interrupt, raised inside a PETSc callback, came back as PETSc's error
            return _stopped(comm)
        return _agree_and_exit(comm, 70, f"internal error: {error!r}", traceback.format_exc())


if __name__ == "__main__":
    sys.exit(main())
