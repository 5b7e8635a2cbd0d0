#!/usr/bin/env python
"""Numerical-stability stress suite (the cases are in ``contactpetsc/stability.py``).

    python scripts/stress.py [--reduced] [--markdown docs/stability.md]
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from contactpetsc import stability  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=stability.__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reduced", action="store_true", help="the test suite's subset (under a minute)")
    parser.add_argument("--markdown", help="write the tables here (docs/stability.md)")
    args = parser.parse_args(argv)
    rows = stability.run_all(args.reduced)
    conditions = stability.condition_numbers((8, 16, 32) if args.reduced else (8, 16, 32, 48, 64))
    for row in conditions:
        print(f"cond n = {row['n']:3d}: {row['condition']:.3g}, p0 error {row['error_max_pressure']:.2e}")
    if args.markdown:
        with open(args.markdown, "w") as stream:
            stream.write(stability.markdown(rows, conditions, args.reduced))
    print(stability.tally_line(rows))
    return 1 if stability.tally(rows)[2] else 0


if __name__ == "__main__":
    sys.exit(main())
