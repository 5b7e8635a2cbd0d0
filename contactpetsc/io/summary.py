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
