"""The benchmarks' shared harness: each case in a process of its own with pinned threads, medians of
repeats, peak memory by GNU time, a markdown table, and JSON with the machine and the stack.

A benchmark script imports it (``import harness``: the script's own folder is on ``sys.path``),
builds its cases and calls :func:`main`; nothing here inserts paths or imports the package at import
time.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

# one BLAS/OpenMP thread in every timing: OpenBLAS spins a second thread on one rank
PINNED = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "BLIS_NUM_THREADS": "1",
}
GNU_TIME = "/usr/bin/time"


def environment():
    """This process's environment with the threads pinned."""
    return dict(os.environ, **PINNED)


def require_pinned():
    """For a script that measures in its own process: say so when its BLAS threads were not pinned
    before it started (they cannot be pinned once numpy has loaded its BLAS); True when they are."""
    unpinned = [
        name for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS") if os.environ.get(name) != "1"
    ]
    if unpinned:
        print(
            f"note: {', '.join(unpinned)} not 1: run as `OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 "
            f"python {os.path.basename(sys.argv[0])} ...` for timings that compare (a second BLAS "
            "thread spins on one rank)",
            file=sys.stderr,
        )
    return not unpinned


def parser(description):
    """The options every benchmark has: ``--repeats``, ``--markdown``, ``--json``, ``--only``."""
    made = argparse.ArgumentParser(
        description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    made.add_argument(
        "--repeats", type=int, default=3, help="runs of each case; the median is reported"
    )
    made.add_argument("--markdown", help="write the table here (a docs/*.md file)")
    made.add_argument("--json", help="write the rows, the machine and the stack here")
    made.add_argument(
        "--only", action="append", help="run only the cases whose name contains this (repeatable)"
    )
    return made


def run(command, timeout=3600):
    """Run ``command`` pinned; ``(seconds, peak kB by GNU time, completed process)``."""
    with tempfile.NamedTemporaryFile("r", suffix=".time") as peak:
        started = time.perf_counter()
        completed = subprocess.run(
            [GNU_TIME, "-f", "%M", "-o", peak.name, *command],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=environment(),
        )
        elapsed = time.perf_counter() - started
        lines = peak.read().split()
    kilobytes = int(lines[-1]) if lines and lines[-1].isdigit() else None
    return elapsed, kilobytes, completed


def case_process(script, *args, launcher=(), timeout=3600, env=None):
    """``script --case ARGS`` in a process of its own, pinned (under ``launcher``, e.g.
    ``[mpiexec, -n, 2]``): the JSON of the last line it prints; its error output in a RuntimeError
    if it fails."""
    command = [
        *launcher,
        sys.executable,
        os.path.abspath(script),
        "--case",
        *(str(arg) for arg in args),
    ]
    completed = subprocess.run(
        command,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=environment() if env is None else env,
    )
    if completed.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{completed.stderr[-2000:]}")
    return json.loads(completed.stdout.strip().splitlines()[-1])


def contactpetsc(*args):
    """The command line of this environment's contactpetsc."""
    return [sys.executable, "-m", "contactpetsc", *args]


def median(values):
    return statistics.median(values) if values else None


def repeated(command, repeats, timeout=3600):
    """``repeats`` runs of ``command``: ``{seconds, peak_kb}`` as medians, and the last completed
    process."""
    times, peaks, completed = [], [], None
    for _ in range(repeats):
        elapsed, kilobytes, completed = run(command, timeout)
        if completed.returncode:
            break
        times.append(elapsed)
        peaks.append(kilobytes)
    return {"seconds": median(times), "peak_kb": median(peaks), "runs": len(times)}, completed


def json_case(script, arguments, repeats):
    """``repeats`` runs of ``script --case *arguments``, a process each that prints its row as the
    last JSON line: the last row, its ``time`` the median of the rows' and ``peak_mb`` the median
    of the processes' peaks (GNU time), with the runs' ``times`` and ``peaks_mb``."""
    return json_cases(script, [arguments], repeats)[0]


def json_cases(script, argument_sets, repeats):
    """As :func:`json_case` for each of ``argument_sets``, their runs interleaved (the first
    case's first run, the second's, ..., then the second runs): a slow phase of a shared machine
    then falls on every case of a repeat, not on all repeats of one case, and the ratios of
    their medians stay fair."""
    rows = [{"times": [], "peaks_mb": []} for _ in argument_sets]
    for _ in range(repeats):
        for arguments, measured in zip(argument_sets, rows, strict=True):
            _, peak_kb, completed = run([sys.executable, script, "--case", *map(str, arguments)])
            if completed.returncode:
                raise RuntimeError(completed.stderr[-2000:])
            row = json.loads(completed.stdout.strip().splitlines()[-1])
            measured["times"].append(row["time"])
            measured["peaks_mb"].append(peak_kb / 1024.0)
            measured.update({key: value for key, value in row.items() if key != "time"})
    for measured in rows:
        measured.update(time=median(measured["times"]), peak_mb=median(measured["peaks_mb"]))
    return rows


def markdown_table(headers, rows):
    """A markdown table of ``rows`` (sequences of cells, already formatted)."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def machine():
    """The machine and the stack the numbers were measured on."""
    info = {
        "host": platform.node(),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "pinned": PINNED,
    }
    try:
        with open("/proc/meminfo") as stream:
            info["memory_kb"] = int(stream.readline().split()[1])
    except (OSError, ValueError, IndexError):
        pass
    completed = subprocess.run(
        contactpetsc("info", "--json"), capture_output=True, text=True, env=environment()
    )
    try:
        info["stack"] = json.loads(completed.stdout)
    except ValueError:
        info["stack"] = completed.stdout.strip()
    return info


def selected(cases, only):
    """The cases (``[(name, ...)]``) whose name contains one of ``only`` (all without it)."""
    return [case for case in cases if not only or any(part in case[0] for part in only)]


def write(args, title, text, headers, rows, records):
    """Print the table; write it (``--markdown``, with ``text`` above) and the records
    (``--json``)."""
    table = markdown_table(headers, rows)
    print(table)
    if args.markdown:
        with open(args.markdown, "w") as stream:
            stream.write(f"# {title}\n\n{text}\n\n{table}\n")
        print(f"wrote {args.markdown}")
    if args.json:
        with open(args.json, "w") as stream:
            json.dump({"title": title, "machine": machine(), "rows": records}, stream, indent=1)
        print(f"wrote {args.json}")
