"""The architecture as laws: the layering contracts hold, no module imports itself through others,
modules and functions stay short (or say why not), and the registries are the one source of the
option values."""

import ast
import pathlib
import subprocess
import sys

import grimp
import pytest

import ellipgrasp
from ellipgrasp import choices

SOURCE = pathlib.Path(ellipgrasp.__file__).parent
ROOT = SOURCE.parent.parent
#: Longest module (lines) and function body (lines after the docstring) without a stated reason.
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60


def _modules():
    return sorted(SOURCE.rglob("*.py"))


def test_import_contracts_hold():
    """lint-imports (import-linter) with the contracts in pyproject.toml: layers, leaves, trimesh and numba."""
    script = pathlib.Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(script), "--config", str(ROOT / "pyproject.toml")], capture_output=True, text=True,
                          cwd=ROOT)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


def test_no_import_cycle():
    """Depth-first search over every direct import between ellipgrasp modules (grimp's graph,
    function-local imports included): no module reaches itself. A package's ``__init__`` importing
    its own submodules is not a cycle unless a submodule imports the package back."""
    graph = grimp.build_graph("ellipgrasp")
    state, stack = {}, []

    def visit(module):
        state[module] = "open"
        stack.append(module)
        for target in sorted(graph.find_modules_directly_imported_by(module)):
            if state.get(target) == "open":
                cycle = stack[stack.index(target):] + [target]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if target not in state:
                visit(target)
        stack.pop()
        state[module] = "done"

    for module in sorted(graph.modules):
        if module not in state:
            visit(module)
    assert len(state) > 40  # the graph was really built


def _reason(docstring):
    return docstring is not None and "Length:" in docstring


def test_modules_and_functions_are_short_or_say_why():
    """Modules of at most MAX_MODULE_LINES lines and functions of at most MAX_FUNCTION_LINES
    lines of body, unless the docstring states the reason on a ``Length:`` line."""
    long_ones = []
    for path in _modules():
        text = path.read_text()
        tree = ast.parse(text)
        if text.count("\n") > MAX_MODULE_LINES and not _reason(ast.get_docstring(tree)):
            long_ones.append(f"{path.relative_to(SOURCE)}: {text.count(chr(10))} lines")
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                body = node.body[1:] if ast.get_docstring(node) is not None and len(node.body) > 1 else node.body
                length = node.end_lineno - body[0].lineno + 1
                if length > MAX_FUNCTION_LINES and not _reason(ast.get_docstring(node)):
                    long_ones.append(f"{path.relative_to(SOURCE)}: {node.name} has {length} lines")
    assert not long_ones, long_ones


def test_package_is_typed():
    assert (SOURCE / "py.typed").is_file()


def test_registries_are_the_one_source_of_option_values():
    """Each Literal type's values are the tuple the validators and the command line use."""
    from ellipgrasp.cli import build_parser
    from ellipgrasp.evaluation import METHODS
    from ellipgrasp.mesh import SHAPES

    assert tuple(METHODS) == choices.METHOD_NAMES
    assert tuple(SHAPES) == choices.SHAPE_NAMES
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices
    def option(command, flag):
        return next(a for a in sub[command]._actions if flag in a.option_strings)
    assert tuple(option("evaluate", "--method").choices) == choices.METHOD_NAMES
    for command in ("evaluate", "plan", "show"):
        assert tuple(option(command, "--cone").choices) == choices.CONE_NAMES  # "tight" included
    assert tuple(option("evaluate", "--norm").choices) == choices.NORMS
    assert tuple(option("evaluate", "--test").choices) == choices.TESTS
    assert tuple(option("evaluate", "--confocal").choices) == choices.CONFOCAL_ROOTS


def test_every_module_is_in_a_layer():
    """The contracts only check what they name: every top-level module and package of ellipgrasp,
    and every module of ellipgrasp.methods, is in a layer of pyproject.toml."""
    import tomllib

    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    named = set()
    for contract in contracts:
        for layer in contract.get("layers", []):
            prefix = contract["containers"][0] + "." if "containers" in contract else ""
            named |= {prefix + name.strip() for name in layer.split("|")}
    top = {f"ellipgrasp.{p.stem if p.is_file() else p.name}" for p in SOURCE.iterdir()
           if (p.suffix == ".py" and p.stem not in ("__init__", "__main__")) or (p / "__init__.py").is_file()}
    methods = {f"ellipgrasp.methods.{p.stem if p.is_file() else p.name}" for p in (SOURCE / "methods").iterdir()
               if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}
    assert top - named == set() and methods - named == set()
