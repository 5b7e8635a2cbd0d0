"""``summary.json``: the scalar results, for scripts and other tools."""
import json
import math
import os


def _clean(value):
    """JSON has no NaN or infinity: write them as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {key: _clean(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(item) for item in value]
    if hasattr(value, "item"):
        return _clean(value.item())
    return value


def write_summary(directory, summary, name="summary.json"):
    """Write ``summary`` (a dict) as indented JSON. Not collective."""
    path = os.path.join(directory, name)
    with open(path, "w") as stream:
        json.dump(_clean(summary), stream, indent=2, allow_nan=False)
        stream.write("\n")
    return [path]


def write_boundary(directory, basename, points):
    """The fitted contact-boundary points as ``<basename>_boundary.csv`` (x, y in mm). Not collective.

    ParaView reads it with its CSV reader ("Table To Points" to draw it).
    """
    import numpy as np

    path = os.path.join(directory, f"{basename}_boundary.csv")
    np.savetxt(path, np.asarray(points, dtype=float).reshape(-1, 2), delimiter=",", header="x_mm,y_mm",
               comments="", fmt="%.10g")
    return [path]
