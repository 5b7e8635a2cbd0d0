#!/usr/bin/env python
"""Solve every scene of ``configs/`` and save or compare the summary numbers.

    python scripts/compare_summaries.py --save docs/config_summaries.json
    python scripts/compare_summaries.py --against docs/config_summaries.json [--rtol 1e-12]

The summary is flattened to its leaves (``reference.error_approach``,
``stress_intensity.upper[3]``, ...); times and versions are left out.  A
number matches when the relative difference is at most ``--rtol``, or when
both values are round-off itself (``|v| < --floor``: residuals such as the
relative penetration, whose last bits depend on the order of a sum).  Other
leaves (method names, flags) must be equal.  A leaf that only the new run has
is listed, not a failure; one that it lacks is.  Exit 1 on any mismatch.
Runs on one process (``MPI.COMM_SELF``) so that the numbers do not depend on
the rank count; ``tests/mpi`` checks that.
"""
import argparse
import glob
import json
import math
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# leaves that are measurements of the run, not results
SKIPPED = ("wall_time", "setup_time", "solve_time", "write_time", "time", "versions", "warnings")


def flatten(value, prefix=""):
    """``{dotted.path: leaf}`` of a summary (lists indexed as ``name[i]``)."""
    if isinstance(value, dict):
        leaves = {}
        for key, item in value.items():
            if key in SKIPPED:
                continue
            leaves.update(flatten(item, f"{prefix}.{key}" if prefix else key))
        return leaves
    if isinstance(value, (list, tuple)):
        leaves = {}
        for index, item in enumerate(value):
            leaves.update(flatten(item, f"{prefix}[{index}]"))
        return leaves
    return {prefix: value}


def solve_configs(pattern, report):
    from mpi4py import MPI

    import contactpetsc
    from contactpetsc import load_scene, solve

    report(f"contactpetsc from {os.path.dirname(contactpetsc.__file__)}")
    summaries = {}
    for path in sorted(glob.glob(pattern)):
        started = time.perf_counter()
        scene = load_scene(path, comm=MPI.COMM_SELF)
        result = solve(scene, comm=MPI.COMM_SELF)
        name = os.path.basename(path)
        summaries[name] = flatten(result.summary)
        report(f"{name}: {len(summaries[name])} values in {time.perf_counter() - started:.1f} s")
    return summaries


def matches(old, new, rtol, floor):
    numbers = (int, float)
    if isinstance(old, bool) or isinstance(new, bool) or not (isinstance(old, numbers) and isinstance(new, numbers)):
        return old == new
    if math.isnan(old) or math.isnan(new):
        return math.isnan(old) and math.isnan(new)
    if abs(old) < floor and abs(new) < floor:
        return True
    return abs(old - new) <= rtol * max(abs(old), abs(new))


def compare(saved, current, rtol, floor, report):
    """Report every difference; returns the number of mismatches."""
    mismatches = 0
    for name in sorted(set(saved) | set(current)):
        if name not in current or name not in saved:
            report(f"{name}: only in the {'saved' if name in saved else 'current'} run")
            mismatches += name in saved
            continue
        old, new = saved[name], current[name]
        worst, compared = 0.0, 0
        for key in sorted(old):
            if key not in new:
                report(f"{name}: {key} is missing")
                mismatches += 1
            elif not matches(old[key], new[key], rtol, floor):
                report(f"{name}: {key} was {old[key]!r}, now {new[key]!r}")
                mismatches += 1
            else:
                compared += 1
                size = max(abs(old[key]), abs(new[key])) if isinstance(old[key], float) else 0.0
                if isinstance(new[key], float) and size >= floor:
                    worst = max(worst, abs(old[key] - new[key]) / size)
        added = sorted(set(new) - set(old))
        report(f"{name}: {compared} of {len(old)} values match (largest relative difference {worst:.1e})"
               + (f"; new: {', '.join(sorted({key.split('.')[0].split('[')[0] for key in added}))}" if added else ""))
    return mismatches


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--save", help="write the flattened summaries to this JSON file")
    action.add_argument("--against", help="compare with the summaries saved in this JSON file")
    parser.add_argument("--configs", default=os.path.join(ROOT, "configs", "*.toml"))
    parser.add_argument("--rtol", type=float, default=1e-12)
    parser.add_argument("--floor", type=float, default=1e-12,
                        help="values below this in magnitude on both sides are round-off and match")
    args = parser.parse_args()
    current = solve_configs(args.configs, lambda line: print(line, flush=True))
    if args.save:
        with open(args.save, "w") as stream:
            json.dump(current, stream, indent=1, sort_keys=True)
        print(f"saved {len(current)} summaries to {args.save}")
        return 0
    with open(args.against) as stream:
        saved = json.load(stream)
    mismatches = compare(saved, current, args.rtol, args.floor, lambda line: print(line, flush=True))
    print(f"{mismatches} mismatches (rtol {args.rtol:g}, floor {args.floor:g})")
    return 1 if mismatches else 0


if __name__ == "__main__":
    sys.exit(main())
