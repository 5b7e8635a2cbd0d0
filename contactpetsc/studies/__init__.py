"""Studies of many solves: ``converge`` (refined blankets), ``sweep`` (parameter grids) and
``stress`` (the numerical-stability suite). Each is a command of the command line and a function
here."""

from .converge import check_study, converge, level_counts, write_study
from .sweep import parse_setting, shown, sweep, sweep_scenes, write_sweep

__all__ = [
    "check_study",
    "converge",
    "level_counts",
    "parse_setting",
    "shown",
    "sweep",
    "sweep_scenes",
    "write_study",
    "write_sweep",
]
