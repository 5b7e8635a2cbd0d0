"""What every command shares: rank-0 output, and errors and interrupts that end every rank alike."""

import os
import signal
import sys
import time

EXIT_INTERRUPTED = 130
# how long ranks wait for each other in the error handler before aborting
ERROR_AGREEMENT_SECONDS = 15.0
# ... and after an interrupt, which reaches every rank at once (mpiexec forwards it): a rank that it
# found inside a collective waits there for the others, which handled it, for ever; and Open MPI's
# mpiexec sends SIGKILL one second after its SIGTERM (odls_base_sigkill_timeout), so the message
# must come before that
INTERRUPT_AGREEMENT_SECONDS = 0.5
# how long a rank that aborts the job waits after writing its message: the launcher stops the
# job at once and dropped the message of one that did not (an interrupted 2-rank MPICH run, rank 0
# held in a collective, rank 1's message written and lost: 1 interrupt in 40 on a loaded machine);
# within Open MPI's second before SIGKILL, with INTERRUPT_AGREEMENT_SECONDS
ABORT_FLUSH_SECONDS = 0.3


class Printer:
    """Rank-0 output with the chosen verbosity."""

    def __init__(self, comm, quiet=False, verbose=False):
        self.enabled = comm.Get_rank() == 0 and not quiet
        self.verbose = verbose
        # a mirror-reduced solve counts the patches of the part it solves: the step lines say which
        # part
        self.reduced = ""

    def __call__(self, text=""):
        if self.enabled:
            print(text, flush=True)

    def step(self, record):
        """One line per iteration record: every one with --verbose, else the first ten, every tenth
        and the last."""
        if not self.enabled:
            return
        if not (
            self.verbose or record.iteration <= 10 or record.iteration % 10 == 0 or record.converged
        ):
            return
        line = (
            f"  step {record.iteration:3d}  contact {record.contact_patches:9d}{self.reduced}  "
            f"left {record.left:7d}  entered {record.entered:6d}  residual {record.residual:.2e}  "
            f"approach {record.approach:.9g} mm  {record.wall_time:7.2f} s"
        )
        counters = (
            record.counters
            if self.verbose
            else {k: v for k, v in record.counters.items() if k.endswith("_iterations")}
        )
        line += "".join(
            f"  {name.replace('_iterations', '')} {_counter(value)}"
            for name, value in counters.items()
        )
        print(line, flush=True)


def _counter(value):
    return f"{value:.3e}" if isinstance(value, float) else str(value)


def agree_and_exit(comm, code, message, trace=None, label="error", seconds=ERROR_AGREEMENT_SECONDS):
    """Exit cleanly if every rank failed within ``seconds``, abort the job otherwise (never
    hang)."""
    request = comm.Ibarrier()
    deadline = time.monotonic() + seconds
    while not request.Test():
        if time.monotonic() > deadline:
            sys.stderr.write(f"contactpetsc: {label} on rank {comm.Get_rank()}: {message}\n")
            if trace:
                sys.stderr.write(trace)
            sys.stderr.flush()
            time.sleep(ABORT_FLUSH_SECONDS)
            comm.Abort(code)
        time.sleep(0.01)
    if comm.Get_rank() == 0:
        if trace:
            sys.stderr.write(trace)
        sys.stderr.write(f"contactpetsc: {label}: {message}\n")
        sys.stderr.flush()
    # no rank exits before rank 0 has written: MPICH's launcher answers a rank's non-zero exit by
    # killing the others, which took rank 0's message with it now and then (an interrupted 2-rank
    # run with an empty stderr)
    written = comm.Ibarrier()
    deadline = time.monotonic() + seconds
    while not written.Test() and time.monotonic() < deadline:
        time.sleep(0.01)
    return code


# the signals received (a PETSc callback that the interrupt stops reports it as its own error)
INTERRUPTS = []


def interrupted(signum, frame):
    name = signal.Signals(signum).name
    INTERRUPTS.append(name)
    raise KeyboardInterrupt(f"interrupted ({name})")


def stopped(comm):
    """Exit 130 with a message: cleanly when every rank was interrupted, else (a rank that the
    signal reached inside a collective waits there) the job is aborted, never left hanging."""
    return leave(
        agree_and_exit(
            comm,
            EXIT_INTERRUPTED,
            "stopped; no half-written output is left (the files of a run are moved into the output "
            "folder when all are complete)",
            label=f"interrupted ({', '.join(dict.fromkeys(INTERRUPTS)) or 'SIGINT'})",
            seconds=INTERRUPT_AGREEMENT_SECONDS,
        )
    )


def leave(code):
    """End the process now with ``code``, without PETSc's and MPI's finalisation.

    Ranks that an interrupt or an unexpected error unwound from different points hold different
    PETSc objects, and PetscFinalize's collective clean-up of them then waits for ever: an
    interrupted 2-rank run under MPICH hung with rank 0 in PetscGarbageCleanup's Allreduce and
    rank 1 in MPI_Finalize (1 interrupt in 34 on a loaded machine). Every rank has agreed and the
    message is written when this is called; the launcher sees each rank's exit code."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def report(line):
    """A line of a one-process command, printed at once (a long study shows its progress)."""
    print(line, flush=True)


def one_process(comm, command, why):
    """A UsageError on every rank when ``command`` is started on more than one rank (``why`` it runs
    on one)."""
    from ..errors import UsageError

    if comm.Get_size() > 1:
        raise UsageError(f"contactpetsc {command} {why}: run it without mpiexec")
