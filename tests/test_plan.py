"""Scene -> plan, table-driven: every "auto" rule of contactpetsc/plan.py, its choice and its
reason.

Each row is a scene and the choices the plan must make for it (operator, preconditioner, method,
symmetry axes, trimming, fallback, frictionless comparison), with a word the reason of the decisive
choice must hold.
"""

import pytest
from mpi4py import MPI

from contactpetsc.builders import RIGID, STEEL, build, hertz, roller
from contactpetsc.plan import make_plan

SLIDING = {"coefficient": 0.5, "compare_frictionless": True}
ALUMINIUM = {"young_modulus": 7.0e4, "poisson_ratio": 0.33}

# (case, scene data, expected choices, (choice whose reason is checked, a word of it))
PLANS = [
    (
        "the paper's Hertz case: small, even, frictionless",
        hertz(20),
        dict(
            operator="dense",
            preconditioner="fourier",
            method="active-set",
            symmetry=("x", "y"),
            trim=False,
            fallback=None,
            frictionless_comparison=False,
        ),
        ("symmetry", "even"),
    ),
    (
        "beyond the dense limit: FFT and the constrained CG",
        hertz(80),
        dict(operator="fft", preconditioner="fourier", method="cg", symmetry=(), trim=False),
        ("method", "symmetric"),
    ),
    (
        "large enough to trim",
        hertz(128, size=24.0),
        dict(operator="fft", method="cg", trim=True),
        ("trim", "quadratic"),
    ),
    (
        "dense without symmetry reduction asked",
        hertz(20, solver={"symmetry": "none"}),
        dict(operator="dense", method="cg", symmetry=()),
        ("symmetry", "solver.symmetry"),
    ),
    (
        "coupled friction (dissimilar bodies) on a uniform blanket: the fixed point, the active "
        "set as fallback",
        hertz(80, body1=RIGID, friction=SLIDING),
        dict(
            operator="fft",
            method="fixed-point",
            fallback="active-set",
            frictionless_comparison=True,
            symmetry=(),
        ),
        ("method", "K2 != 0"),
    ),
    (
        "friction between identical bodies: K2 = 0, frictionless numbers, no comparison",
        hertz(80, body1=STEEL, body2=STEEL, friction=SLIDING),
        dict(method="cg", frictionless_comparison=False),
        ("frictionless_comparison", "K2 = 0"),
    ),
    (
        "a graded roller: dense, no preconditioner, the active set",
        roller(16, 32, spacing_y="cosine"),
        dict(operator="dense", preconditioner="none", method="active-set", symmetry=()),
        ("operator", "graded"),
    ),
    (
        "singular roller ends: not symmetric, the active set",
        roller(16, 64, edge_elements="singular", solver={"operator": "fft"}),
        dict(operator="fft", method="active-set", trim=False),
        ("method", "singular"),
    ),
    (
        "the method named: no fallback",
        hertz(80, body1=RIGID, friction=SLIDING, solver={"method": "fixed-point"}),
        dict(method="fixed-point", fallback=None),
        ("method", "solver.method"),
    ),
    (
        "dissimilar elastic bodies with friction, dense: the fixed point on the split dense "
        "operator",
        hertz(20, body1=ALUMINIUM, friction=SLIDING),
        dict(
            operator="dense",
            method="fixed-point",
            split_operator=True,
            symmetry=(),
            frictionless_comparison=True,
        ),
        ("symmetry", "friction"),
    ),
]


@pytest.mark.parametrize("case, data, expected, reason", PLANS, ids=[row[0] for row in PLANS])
def test_the_plan_of_each_scene(case, data, expected, reason):
    plan = make_plan(build(data), MPI.COMM_SELF)
    found = {name: getattr(plan, name) for name in expected}
    assert found == expected, (case, found, plan.reasons)
    name, word = reason
    assert word in plan.reasons[name], (case, name, plan.reasons[name])
    # every choice comes with its reason in the summary
    report = plan.summary().as_dict()
    assert all(report[choice]["reason"] for choice in report if choice != "skipped"), report
