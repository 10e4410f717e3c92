"""The layers of docs/architecture.md hold: the foundation imports nothing above it, no module imports in a cycle,
names are told apart by the registry, not by string conventions, and the rules that judge a result's files live in
one module."""

import ast
from pathlib import Path

import sb3_hopper

PACKAGE = Path(sb3_hopper.__file__).parent
# A module may import the modules of its layer and of the layers below (a package's __init__ is its layer's)
LAYERS = {
    "common": 0,
    "callbacks": 0,
    "reinforce": 1,
    "one_step_ac": 1,
    "sac": 1,
    "registry": 2,
    "configs": 3,
    "run": 4,
    "zoo": 4,
    "experiments": 5,
    "cli": 6,
    "__init__": 7,
}


def _modules() -> dict[str, Path]:
    return {
        ".".join(("sb3_hopper", *path.relative_to(PACKAGE).with_suffix("").parts)): path
        for path in PACKAGE.rglob("*.py")
        if "zoo_configs" not in path.parts
    }


def _nodes(node: ast.AST, type_checking: bool = False):
    """Every node under ``node``, less the blocks of ``if TYPE_CHECKING:`` (annotations only, never run) unless
    ``type_checking``."""
    for child in ast.iter_child_nodes(node):
        type_only = isinstance(child, ast.If) and isinstance(child.test, ast.Name) and child.test.id == "TYPE_CHECKING"
        if type_only and not type_checking:
            continue
        yield child
        yield from _nodes(child, type_checking)


def _imports(path: Path, type_checking: bool = False) -> set[str]:
    """The sb3_hopper modules a file imports, at any depth of its code (and for annotations, with ``type_checking``)."""
    found = set()
    for node in _nodes(ast.parse(path.read_text()), type_checking):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sb3_hopper"):
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name.startswith("sb3_hopper"))
    return found


def _layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS[parts[1] if len(parts) > 1 else "__init__"]


def test_no_module_imports_a_higher_layer():
    modules = _modules()
    for module, path in modules.items():
        for imported in _imports(path) & set(modules):
            assert _layer(imported) <= _layer(module), f"{module} imports {imported}, a higher layer"


def test_common_imports_no_algorithm():
    for module, path in _modules().items():
        if module.startswith(("sb3_hopper.common", "sb3_hopper.callbacks")):
            assert all(imported.startswith(("sb3_hopper.common", "sb3_hopper.callbacks")) for imported in _imports(path))


def test_no_import_cycle():
    """Not even through the imports of annotations (``if TYPE_CHECKING:``): a cycle there is one module's types
    leaning on the module that leans on it."""
    modules = _modules()
    graph = {module: sorted(_imports(path, type_checking=True) & set(modules) - {module}) for module, path in modules.items()}

    def visit(module: str, stack: tuple[str, ...]) -> None:
        assert module not in stack, f"import cycle: {' -> '.join((*stack, module))}"
        for imported in graph[module]:
            if not imported.startswith(module + "."):  # a package importing its own modules is no cycle
                visit(imported, (*stack, module))

    for module in graph:
        visit(module, ())


def test_no_name_string_dispatch_outside_the_registry():
    # Variants are told apart by registry fields, not by the shape of their names
    patterns = ('removesuffix("_tuned")', 'startswith("sac")', '_tuned"', "getattr(stable_baselines3")
    for module, path in _modules().items():
        if module == "sb3_hopper.registry":
            continue
        text = path.read_text()
        assert not [pattern for pattern in patterns if pattern in text], module


def test_no_module_imports_by_name_at_run_time():
    """An sb3_hopper module named in a string (importlib) escapes the layering checks above: none is."""
    for module, path in _modules().items():
        assert 'import_module("sb3_hopper' not in path.read_text(), module


# The rules that decide whether a file a result rests on is what it claims (docs/architecture.md, "Where each rule
# lives"): defined in sb3_hopper/experiments/judge.py, and nowhere else in the package
JUDGE = "sb3_hopper.experiments.judge"
RULES = (
    "UNCOMPARED", "record_differences", "spec_problem", "stopped_differences", "entry_changes", "entry_differences",
    "trained_timesteps", "_record_problem", "_curve_problem", "_csv_problem", "inspect_checkpoint", "broken_record",
    "resumable", "steps_left",  # a checkpoint, not taken at its word; budgets
    "MISSING_CONFIG", "REQUIRED_KEYS", "OPTIONAL_KEYS", "load_result", "identity_problem", "_entry_of", "read_run",
    "whole_work",  # a run folder's files and identity
    "read_record", "record_protocol", "differences", "check_protocol_change", "made_under_another",  # protocol
    "check_ours", "check_rebuildable", "check_links", "check_folders", "check_planned",  # a folder of ours, no link out
    "scan", "_check_entries",  # what a table counts
    "statistics_of", "normalizes", "check_statistics",  # a model's VecNormalize statistics
)  # fmt: skip


def _defined(path: Path) -> set[str]:
    """The names a module defines at its top level: functions, classes, assigned names."""
    names = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(target.id for target in node.targets if isinstance(target, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def test_the_rules_live_in_the_judge_alone():
    modules = _modules()
    assert not set(RULES) - _defined(modules[JUDGE]), "a rule missing from judge.py"
    for module, path in modules.items():
        if module != JUDGE:
            assert not set(RULES) & _defined(path), f"{module} defines a rule of the judge's"


def test_one_run_imports_nothing_of_the_experiments_layer():
    """run.py builds, trains and writes a run; it is given its judge (``run(resume=...)``), never imports it."""
    imported = _imports(PACKAGE / "run.py", type_checking=True)
    assert not [module for module in imported if module.startswith("sb3_hopper.experiments")]
    assert _layer("sb3_hopper.run") < _layer(JUDGE)
