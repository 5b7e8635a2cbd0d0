"""The package's shape: an acyclic import graph, a CG without PETSc, short functions, no cross
imports."""

import ast
import glob
import os
import re
import subprocess
import sys

import pytest

from tests.helpers import ROOT

PACKAGE = os.path.join(ROOT, "contactpetsc")
LONGEST_FUNCTION = 60


def _modules():
    """``{module name: path}`` of every module of the package."""
    modules = {}
    for folder, _, files in os.walk(PACKAGE):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                parts = os.path.relpath(path, ROOT)[:-3].split(os.sep)
                if parts[-1] == "__init__":
                    parts = parts[:-1]
                modules[".".join(parts)] = path
    return modules


def _imported(module, path, tree):
    """Every module that ``module`` imports anywhere in its file (deferred imports inside functions
    too)."""
    is_package = path.endswith("__init__.py")
    package = module if is_package else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module
            names.add(stem)
            # "from . import x" / "from .influence import dense": x may be a module
            names.update(f"{stem}.{alias.name}" for alias in node.names)
    return names


def import_graph():
    modules = _modules()
    graph = {}
    for module, path in modules.items():
        with open(path) as stream:
            tree = ast.parse(stream.read())
        graph[module] = sorted(
            name for name in _imported(module, path, tree) if name in modules and name != module
        )
    return graph


def _find_cycle(graph):
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for target in graph[node]:
            if state.get(target) == "open":
                return stack[stack.index(target) :] + [target]
            if target not in state:
                found = visit(target)
                if found:
                    return found
        state[node] = "done"
        stack.pop()
        return None

    for node in graph:
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_import_graph_is_acyclic():
    graph = import_graph()
    assert len(graph) > 30 and graph["contactpetsc.solver.cg"], "the graph was not built"
    cycle = _find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    assert _find_cycle({"a": ["b"], "b": ["c"], "c": ["a"]}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": ["b"], "b": [], "c": ["a", "b"]}) is None


def test_no_private_names_are_imported_across_modules():
    modules = _modules()
    offenders = []
    for module, path in modules.items():
        with open(path) as stream:
            tree = ast.parse(stream.read())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (
                node.level or (node.module or "").startswith("contactpetsc")
            ):
                offenders += [
                    f"{module}: {alias.name}"
                    for alias in node.names
                    if alias.name.startswith("_") and alias.name != "__version__"
                ]
    assert not offenders, offenders


BLOCK_PETSC = """
import sys

class NoPetsc:
    def find_spec(self, name, path=None, target=None):
        if name == "petsc4py" or name.startswith("petsc4py."):
            raise ImportError("petsc4py is blocked in this test")
        return None

sys.meta_path.insert(0, NoPetsc())
"""


def _run_without_petsc(code):
    completed = subprocess.run(
        [sys.executable, "-c", BLOCK_PETSC + code],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return completed.stdout


def test_the_constrained_cg_loads_and_solves_without_petsc():
    output = _run_without_petsc("""
import contactpetsc.solver.cg
from mpi4py import MPI
from contactpetsc.builders import build, hertz
from contactpetsc.solver import solve
result = solve(build(hertz(64, solver={"operator": "fft", "method": "cg"})), comm=MPI.COMM_SELF)
assert "petsc4py" not in sys.modules
print(result.summary.solve.method, result.summary.reference.error_max_pressure)
""")
    method, error = output.split()
    assert method == "cg" and float(error) < 2e-3, output


def test_the_petsc_block_is_real():
    """The same harness must fail where PETSc is needed (the active set's KSP)."""
    completed = subprocess.run(
        [sys.executable, "-c", BLOCK_PETSC + "import contactpetsc.solver.active_set"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert completed.returncode != 0 and "petsc4py is blocked" in completed.stderr, completed.stderr


def test_solver_package_only_re_exports():
    with open(os.path.join(PACKAGE, "solver", "__init__.py")) as stream:
        tree = ast.parse(stream.read())
    for index, node in enumerate(tree.body):
        is_docstring = (
            index == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
        )
        is_all = isinstance(node, ast.Assign) and [t.id for t in node.targets] == ["__all__"]
        assert is_docstring or is_all or isinstance(node, (ast.Import, ast.ImportFrom)), ast.dump(
            node
        )[:200]


def test_no_function_is_longer_than_sixty_lines():
    long = []
    for module, path in _modules().items():
        with open(path) as stream:
            tree = ast.parse(stream.read())
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > LONGEST_FUNCTION:
                    long.append(f"{module}.{node.name}: {length} lines")
    assert not long, long


@pytest.mark.parametrize("folder, forbidden", [("tests", "scripts"), ("scripts", "tests")])
def test_tests_and_scripts_do_not_import_each_other(folder, forbidden):
    offenders = []
    for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
        for name in files:
            if not name.endswith(".py"):
                continue
            path = os.path.join(dirpath, name)
            with open(path) as stream:
                source = stream.read()
            for node in ast.walk(ast.parse(source)):
                names = (
                    [alias.name for alias in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module or ""]
                    if isinstance(node, ast.ImportFrom)
                    else []
                )
                offenders += [
                    f"{path}: {n}" for n in names if n == forbidden or n.startswith(forbidden + ".")
                ]
            if f"{forbidden}/" in source and "spec_from_file_location" in source:
                offenders.append(f"{path}: loads a file from {forbidden}/")
    assert not offenders, offenders


# the command line's table formats summary.json's dict (issue 24 allows it there, and in the JSON's
# builder)
# the command line's table: the summary's JSON form, row by row
SUMMARY_DICT_READERS = {
    ("contactpetsc/commands/run.py", name)
    for name in (
        "_summary_table",
        "_normal_rows",
        "_boundary_rows",
        "_edge_rows",
        "_subsurface_rows",
        "_reference_rows",
        "_tangential_rows",
    )
}


def _string_keyed_summary_reads(source, allowed_functions=()):
    """``(line, text)`` of every read of a summary by a string key in ``source``:
    ``x.summary["..."]``, ``summary.get("...")``, ``result.summary.friction["k2"]`` (outside the
    functions named)."""
    tree = ast.parse(source)
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name in allowed_functions:
            skipped.update(id(inner) for inner in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if (
            isinstance(node, ast.Subscript)
            and isinstance(node.slice, ast.Constant)
            and isinstance(node.slice.value, str)
            and "summary" in ast.unparse(node.value)
        ):
            found.append((node.lineno, ast.unparse(node)))
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr in ("get", "setdefault", "update", "items", "keys")
            and ast.unparse(node.func.value).endswith("summary")
        ):
            found.append((node.lineno, ast.unparse(node)))
    return found


def test_the_check_of_summary_reads_finds_string_keys():
    source = (
        "def f(result, summary):\n    a = result.summary['max_pressure']\n    b = "
        "summary.get('friction')\n    c = result.summary.friction['k2']\n    d = "
        "result.summary.normal.max_pressure\n"
    )
    assert [line for line, _ in _string_keyed_summary_reads(source)] == [2, 3, 4]
    assert _string_keyed_summary_reads(source, allowed_functions=("f",)) == []


def test_package_code_reads_the_summary_by_attribute():
    """Issue 24: no string-keyed access to the summary in package code outside the module that
    builds the JSON (contactpetsc/summary.py, Block.as_dict) and the command line's table."""
    offenders = []
    for path in _modules().values():
        relative = os.path.relpath(path, ROOT)
        if relative == os.path.join("contactpetsc", "summary.py"):
            continue
        allowed = [name for file, name in SUMMARY_DICT_READERS if file == relative]
        with open(path) as stream:
            offenders += [
                f"{relative}:{line}: {text}"
                for line, text in _string_keyed_summary_reads(stream.read(), allowed)
            ]
    assert not offenders, "\n".join(offenders)


# issue 24: PETSc glue modules, the KSP-based method, the command line's initialisation, the
# environment report
PETSC_IMPORTERS = {
    os.path.join("contactpetsc", "solver", "active_set.py"),
    os.path.join("contactpetsc", "cli.py"),
    os.path.join("contactpetsc", "envcheck.py"),
}


def _imports_petsc4py(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and any(
            alias.name.split(".")[0] == "petsc4py" for alias in node.names
        ):
            return True
        if (
            isinstance(node, ast.ImportFrom)
            and node.level == 0
            and node.module.split(".")[0] == "petsc4py"
        ):
            return True
    return False


def test_petsc4py_is_imported_only_by_its_glue():
    assert _imports_petsc4py(ast.parse("def f():\n    from petsc4py import PETSc\n"))
    assert not _imports_petsc4py(ast.parse("from .petsc import operator_mat\n"))
    importers = set()
    for path in _modules().values():
        with open(path) as stream:
            if _imports_petsc4py(ast.parse(stream.read())):
                importers.add(os.path.relpath(path, ROOT))
    glue = {path for path in importers if re.fullmatch(r"petsc(_\w+)?\.py", os.path.basename(path))}
    assert importers - glue <= PETSC_IMPORTERS, sorted(importers - glue - PETSC_IMPORTERS)


def test_methods_and_domains_follow_their_contracts():
    """Issue 24, item 2: every method the plan can name is a solver.base.Method of that name, and
    the domains are solver.domains.Domain (their solve is the base's: one solve_on for all)."""
    from contactpetsc.plan import METHOD_NAMES
    from contactpetsc.scene import METHODS as SCENE_METHODS
    from contactpetsc.solver.base import Method
    from contactpetsc.solver.domains import Domain, MirrorReduced, WholeBlanket
    from contactpetsc.solver.methods import METHODS

    assert set(METHODS) == set(METHOD_NAMES) and SCENE_METHODS == ("auto", *METHOD_NAMES)
    for name, load in METHODS.items():
        method = load()
        assert issubclass(method, Method) and method.name == name, (name, method)
    for domain in (WholeBlanket, MirrorReduced):
        assert issubclass(domain, Domain) and "solve" not in vars(domain), domain


def test_every_script_uses_the_harness_and_none_inserts_into_sys_path():
    """Issue 24, item 5: the benchmark and study scripts share the harness module (pinned threads,
    cases in processes of their own, tables) and import the installed package, never by editing
    ``sys.path``."""
    scripts = sorted(glob.glob(os.path.join(ROOT, "scripts", "*.py")))
    assert len(scripts) >= 10
    for path in scripts:
        tree = ast.parse(open(path).read())
        edits = [
            node.lineno
            for node in ast.walk(tree)
            if isinstance(node, ast.Attribute)
            and node.attr in ("insert", "append")
            and isinstance(node.value, ast.Attribute)
            and node.value.attr == "path"
            and getattr(node.value.value, "id", None) == "sys"
        ]
        assert not edits, f"{path}:{edits}: sys.path edited"
        if os.path.basename(path) == "harness.py":
            continue
        imported = any(
            isinstance(node, ast.Import) and any(alias.name == "harness" for alias in node.names)
            for node in tree.body
        )
        used = any(
            isinstance(node, ast.Attribute) and getattr(node.value, "id", None) == "harness"
            for node in ast.walk(tree)
        )
        assert imported and used, f"{path} does not use the harness"
