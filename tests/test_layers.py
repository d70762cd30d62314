"""The package's layers, checked on the source (every import, function-local ones included).

fem_model ← the simulation core of dlcc ← mujoco_sim ← the applications (cli, report); MCAP only in the log
modules; no module imports another's private names.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The only modules that read or write MCAP.
LOG_MODULES = {f"dlcc/log/{m}.py" for m in ("__init__", "writer", "reader", "replay", "export")}
#: Application modules, allowed to combine both engines.
APPLICATIONS = {"dlcc/cli.py", "dlcc/reproduce.py"}
#: The simulation core: every module of dlcc but the log's and the applications (case, problem, control,
#: integration, simulation, capacity, study, controllers, sweeps, readings, ...), a module added later included.
CORE = sorted(rel for p in (ROOT / "dlcc").rglob("*.py")
              if (rel := str(p.relative_to(ROOT))) not in LOG_MODULES | APPLICATIONS)


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module, names) of every import statement in the file."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.append((node.module, [a.name for a in node.names]))
    return out


def _package_files() -> list[Path]:
    return sorted(p for d in ("fem_model", "dlcc", "mujoco_sim") for p in (ROOT / d).rglob("*.py"))


def test_the_core_imports_neither_mujoco_nor_mcap():
    for rel in CORE:
        for module, _ in _imports(ROOT / rel):
            assert not module.startswith(("mujoco", "mcap")), f"{rel} imports {module}"


def test_fem_model_imports_nothing_above_it():
    for path in (ROOT / "fem_model").rglob("*.py"):
        for module, _ in _imports(path):
            assert not module.startswith(("dlcc", "mujoco", "mcap")), f"{path.name} imports {module}"


def test_mcap_only_in_the_log_modules_and_mujoco_sim_only_in_applications():
    for path in _package_files():
        rel = str(path.relative_to(ROOT))
        for module, _ in _imports(path):
            if module.startswith("mcap"):
                assert rel in LOG_MODULES, f"{rel} imports {module}"
            if module.startswith("mujoco_sim") and rel.startswith("dlcc/"):
                assert rel in APPLICATIONS, f"{rel} imports {module}"


def test_no_module_imports_another_modules_private_names():
    for path in [*_package_files(), *(ROOT / "tests").glob("*.py"), *(ROOT / "benchmarks").glob("*.py")]:
        for module, names in _imports(path):
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            assert not private, f"{path.relative_to(ROOT)} imports {private} from {module}"


def _package_module_names(tree: ast.AST) -> set[str]:
    """The names a file binds to modules of the package (``import dlcc.x as y``, ``from dlcc import x``)."""
    ours = ("dlcc", "fem_model", "mujoco_sim")
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.asname or a.name.split(".")[0] for a in node.names if a.name.split(".")[0] in ours}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in ours:
            base = ROOT.joinpath(*node.module.split("."))
            names |= {a.asname or a.name for a in node.names
                      if (base / f"{a.name}.py").is_file() or (base / a.name / "__init__.py").is_file()}
    return names


def test_no_package_module_reaches_into_another_modules_private_names():
    """``module._name`` on a module of the package, as :func:`test_no_module_imports_another_modules_private_names`
    forbids ``from module import _name`` (the tests may, to check a module's insides)."""
    for path in _package_files():
        tree = ast.parse(path.read_text(), str(path))
        modules = _package_module_names(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                root = node.value
                while isinstance(root, ast.Attribute):
                    root = root.value
                assert not (isinstance(root, ast.Name) and root.id in modules), \
                    f"{path.relative_to(ROOT)}:{node.lineno} reads {node.attr} of a module"


def test_one_exception_tree():
    """Every exception the package defines is a DlccError (and so a ValueError), the model's under ModelError."""
    import importlib
    import inspect

    from dlcc.errors import DlccError, ModelError

    defined = []
    for path in _package_files():
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        module = importlib.import_module(name)
        defined += [c for _, c in inspect.getmembers(module, inspect.isclass)
                    if issubclass(c, BaseException) and c.__module__ == name]
    assert {c.__name__ for c in defined} >= {"DlccError", "CaseFileError", "UnreachablePathError"}
    for cls in defined:
        assert issubclass(cls, DlccError) and issubclass(cls, ValueError), cls
        if cls.__module__.startswith("fem_model") and cls is not DlccError:
            assert issubclass(cls, ModelError), cls


#: Where the package may raise a built-in error, besides pydantic validators (``@model_validator`` and
#: ``@field_validator`` methods, whose ValueError pydantic turns into the case file's message): the number check
#: those call, the case's spec dispatchers (programming errors, not input), and invariants whose failure is a bug and
#: must show its traceback, not pass for a bad design in a sweep that records DlccErrors as failed rows: the exact
#: search's bracket that cannot shrink, a joint missing from the generated MJCF, a drawing that crashed.
BUILTIN_RAISES_ALLOWED = {("dlcc/case.py", "scalar_function"), ("dlcc/case.py", "planar_path"),
                          ("dlcc/case_table.py", "_check_numbers"), ("dlcc/figure_workers.py", "_draw_in_forks"),
                          ("dlcc/capacity.py", "bracket_in_batches"), ("mujoco_sim/model.py", "_addr")}


def _is_validator(func: ast.AST) -> bool:
    """A pydantic validator method (``@model_validator(...)`` or ``@field_validator(...)``)."""
    return any(isinstance(d, ast.Call) and isinstance(d.func, ast.Name)
               and d.func.id in ("model_validator", "field_validator") for d in func.decorator_list)


def test_errors_that_reach_a_user_are_in_the_one_tree():
    """``raise ValueError/TypeError/KeyError/RuntimeError(...)`` only where :data:`BUILTIN_RAISES_ALLOWED` says; every
    other error the package raises is a DlccError (whose message the command line prints, without a traceback)."""
    builtin = {"ValueError", "TypeError", "KeyError", "RuntimeError", "IndexError", "OSError", "Exception"}
    found = set()

    def visit(node: ast.AST, rel: str, function: str) -> None:  # each raise counts for its innermost function
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if not _is_validator(child):
                    visit(child, rel, child.name)
                continue
            if isinstance(child, ast.Raise) and isinstance(child.exc, ast.Call) and \
                    isinstance(child.exc.func, ast.Name) and child.exc.func.id in builtin:
                found.add((rel, function))
            visit(child, rel, function)

    for path in _package_files():
        visit(ast.parse(path.read_text(), str(path)), str(path.relative_to(ROOT)), "<module>")
    assert found <= BUILTIN_RAISES_ALLOWED, sorted(found - BUILTIN_RAISES_ALLOWED)
    assert found == BUILTIN_RAISES_ALLOWED, f"no built-in raise left: {sorted(BUILTIN_RAISES_ALLOWED - found)}"
