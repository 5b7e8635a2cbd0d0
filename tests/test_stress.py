"""The reduced numerical-stability stress suite (scripts/stress.py --reduced)."""
import importlib.util
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_suite():
    spec = importlib.util.spec_from_file_location("stress", os.path.join(ROOT, "scripts", "stress.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_hard_case_is_right_or_a_clear_error():
    suite = load_suite()
    rows = suite.run_all(reduced=True, report=lambda line: None)
    failures = [f"{row['case']}: {'; '.join(row['problems'])}" for row in rows if row["status"] != "pass"]
    assert not failures, "\n".join(failures)
    names = " ".join(row["case"] for row in rows)
    for family in ("grid", "aspect", "nu =", "load x", "edge", "friction", "radius", "rough", "lengths"):
        assert family in names, family


def test_accuracy_does_not_degrade_with_the_condition_number():
    rows = load_suite().condition_numbers((8, 16, 32))
    conditions = [row["condition"] for row in rows]
    assert all(b > a for a, b in zip(conditions, conditions[1:])), conditions  # grows with the grid
    errors = [row["error_max_pressure"] for row in rows]
    assert all(b < a for a, b in zip(errors, errors[1:])), errors  # while the error keeps falling
    assert all(row["load_error"] < 1e-10 and row["penetration"] < 1e-8 for row in rows)
