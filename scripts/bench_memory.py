#!/usr/bin/env python
"""The memory estimate (contactpetsc/memory.py, in summary.json's ``memory``) against the measured
peak.

    python scripts/bench_memory.py [--repeats 1] [--markdown docs/memory.md] [--json
    docs/memory.json]

Every scene of ``configs/`` as it is (its own output formats) and the benchmark sizes (Hertz with
the CG to 2048², the active set and the fixed point to 1024², the dense operator at 64², a dense
graded roller, the Hertz shift of ``bench_stick_slip.py`` to 2048²), each ``contactpetsc run`` in
a process of its own under GNU time (``%M``, the peak resident set), one rank, pinned threads. A
row passes when the estimate is within 30 % of the measured peak.
"""

import glob
import json
import os
import sys
import tempfile

import harness

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOLERANCE = 0.3


def benchmark_scenes():
    """``[(name, scene table)]`` of the benchmark sizes."""
    from contactpetsc import builders

    rigid = builders.RIGID
    return [
        ("hertz cg 256²", builders.hertz(256, solver={"operator": "fft", "method": "cg"})),
        ("hertz cg 512²", builders.hertz(512, solver={"operator": "fft", "method": "cg"})),
        ("hertz cg 1024²", builders.hertz(1024, solver={"operator": "fft", "method": "cg"})),
        ("hertz cg 2048²", builders.hertz(2048, solver={"operator": "fft", "method": "cg"})),
        (
            "hertz active set 256²",
            builders.hertz(256, solver={"operator": "fft", "method": "active-set"}),
        ),
        (
            "hertz active set 512²",
            builders.hertz(512, solver={"operator": "fft", "method": "active-set"}),
        ),
        (
            "hertz dense 64²",
            builders.hertz(
                64, solver={"operator": "dense", "symmetry": "none", "method": "active-set"}
            ),
        ),
        (
            "sliding fixed point 512²",
            builders.hertz(
                512, body2=rigid, solver={"operator": "fft"}, friction={"coefficient": 0.5}
            ),
        ),
        (
            "sliding fixed point 1024²",
            builders.hertz(
                1024, body2=rigid, solver={"operator": "fft"}, friction={"coefficient": 0.5}
            ),
        ),
        ("graded roller dense 48x96", builders.roller(48, 96, spacing_y="cosine")),
        *((f"hertz shift {n}²", _shift(builders, n)) for n in (512, 1024, 2048)),
        *((f"periodic rough cg {n}²", _periodic(builders, n, 0.0)) for n in (1024, 2048)),
        ("periodic rough sliding 1024²", _periodic(builders, 1024, 0.3)),
    ]


def _periodic(builders, n, coefficient):
    """Issue 29's generated surface (scripts/rough_peers.py's) at 2 % contact on a periodic
    blanket, frictionless or sliding; summary only."""
    data = builders.periodic_rough(n, 200.0, short_cutoff=4.0 / 256)
    data["output"] = {"formats": ["summary"]}
    if coefficient:
        data["friction"] = {"coefficient": coefficient}
    return data


def _shift(builders, n):
    """The Hertz case under a tangential force of 0.5 mu P (mu 0.5; scripts/bench_stick_slip.py's
    shift)."""
    data = builders.hertz(
        n,
        solver={"operator": "fft", "method": "cg"},
        friction={"coefficient": 0.5, "regime": "shift"},
    )
    data["tangential"] = {"force": [0.25 * 88960.0, 0.0]}
    return data


def cases(folder):
    """``[(name, scene path)]``: the configs, then the benchmark scenes written as TOML into
    ``folder``."""
    from contactpetsc.builders import to_toml

    found = [
        (os.path.basename(path), path)
        for path in sorted(glob.glob(os.path.join(ROOT, "configs", "*.toml")))
    ]
    for name, data in benchmark_scenes():
        path = os.path.join(folder, name.replace(" ", "_").replace("²", "") + ".toml")
        with open(path, "w") as stream:
            stream.write(to_toml(data))
        found.append((name, path))
    return found


def measure(name, path, folder, repeats):
    output = os.path.join(
        folder, "out_" + name.replace(" ", "_").replace("²", "").replace(".toml", "")
    )
    measured, completed = harness.repeated(
        harness.contactpetsc("run", path, "--output", output, "--quiet"), repeats
    )
    if completed.returncode:
        return {"case": name, "error": completed.stderr.strip()[-300:]}
    with open(os.path.join(output, "summary.json")) as stream:
        summary = json.load(stream)
    memory = summary["memory"]
    peak = measured["peak_kb"] * 1024.0
    return {
        "case": name,
        "grid": summary["grid"],
        "method": summary["method"],
        "operator": summary["operator"],
        "estimate": memory["estimate"],
        "stage": memory["peak_stage"],
        "measured": peak,
        "ratio": memory["estimate"] / peak,
        "seconds": measured["seconds"],
    }


def main(argv=None):
    args = harness.parser(__doc__).parse_args(argv)
    rows, records = [], []
    with tempfile.TemporaryDirectory() as folder:
        for name, path in harness.selected(cases(folder), args.only):
            record = measure(name, path, folder, args.repeats)
            records.append(record)
            if "error" in record:
                rows.append((name, "", "", "", "", "", f"error: {record['error']}"))
                continue
            passed = abs(record["ratio"] - 1.0) <= TOLERANCE
            rows.append(
                (
                    name,
                    f"{record['grid'][0]} x {record['grid'][1]}",
                    f"{record['operator']}, {record['method']}",
                    f"{record['estimate'] / 2**20:.0f} ({record['stage']})",
                    f"{record['measured'] / 2**20:.0f}",
                    f"{record['ratio']:.2f}",
                    "yes" if passed else "NO",
                )
            )
            print(
                f"{name}: estimate {record['estimate'] / 2**20:.0f} MiB, measured "
                f"{record['measured'] / 2**20:.0f} MiB, ratio {record['ratio']:.2f}",
                flush=True,
            )
    text = (
        "Estimated against measured peak memory of one rank (GNU time `%M`), "
        "`scripts/bench_memory.py`, pinned threads, the packaged stack; the estimate is "
        "`summary.json`'s `memory.estimate`, computed before the solve (`contactpetsc/memory.py`: "
        "the process and the largest stage). A row is within the tolerance when the estimate is "
        "within 30 % of the measured peak."
    )
    headers = [
        "case",
        "blanket",
        "operator, method",
        "estimate MiB (stage)",
        "measured MiB",
        "ratio",
        "within 30 %",
    ]
    harness.write(
        args, "Memory: the estimate against the measured peak", text, headers, rows, records
    )
    return 0 if all("error" not in r and abs(r["ratio"] - 1.0) <= TOLERANCE for r in records) else 1


if __name__ == "__main__":
    sys.exit(main())
