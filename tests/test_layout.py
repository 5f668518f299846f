"""Module layout: no import cycle, no private import, old paths warn, light imports."""

import ast
import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "tsfmpc"


def module_name(path):
    parts = ["tsfmpc", *path.relative_to(SRC).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path, *, function_level=True):
    """Yield (module, names) imported by `path`.

    At module level, and in functions and methods too unless `function_level`
    is False; not the imports under ``if TYPE_CHECKING:``, which never run.
    """
    tree = ast.parse(path.read_text())
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]

    def walk(nodes):
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                yield from walk(node.orelse)
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                yield node
            elif function_level or not isinstance(
                node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
            ):
                yield from walk(ast.iter_child_nodes(node))

    for node in walk(tree.body):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            yield target, [a.name for a in node.names]
        else:
            for alias in node.names:
                yield alias.name, []


MODULES = {module_name(p): p for p in SRC.rglob("*.py")}


def graph():
    edges = {}
    for name, path in MODULES.items():
        targets = set()
        for target, names in imports(path):
            # `from . import x` may name a submodule
            for candidate in (target, *(f"{target}.{n}" for n in names)):
                if candidate in MODULES and candidate != name:
                    targets.add(candidate)
        edges[name] = targets
    return edges


def test_no_import_cycle():
    """Not even through an import inside a function: it runs too."""
    edges = graph()
    state = {}

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(edges[node]):
            if state.get(nxt) == "open":
                cycle = [*stack[stack.index(nxt) :], nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])


def test_the_check_finds_a_cycle_when_there_is_one(monkeypatch):
    """The walker itself: a planted back edge is reported."""
    edges = graph()
    edges["tsfmpc.protocols"] = {*edges["tsfmpc.protocols"], "tsfmpc.simulation.run"}
    monkeypatch.setattr(sys.modules[__name__], "graph", lambda: edges)
    with pytest.raises(pytest.fail.Exception, match="import cycle"):
        test_no_import_cycle()


def test_no_private_name_is_imported_from_another_module():
    offences = [
        f"{name}: {target}.{imported}"
        for name, path in MODULES.items()
        for target, names in imports(path)
        for imported in names
        if imported.startswith("_")
        and not imported.startswith("__")
        and target.startswith("tsfmpc")
    ]
    assert not offences, offences


def test_the_check_reads_imports_inside_functions():
    """A planted function-level import is an edge; a TYPE_CHECKING one is not."""
    cli = SRC / "cli" / "simulate.py"
    inside = {target for target, _ in imports(cli)}
    top = {target for target, _ in imports(cli, function_level=False)}
    assert "tsfmpc.simulation" in inside - top  # imported inside run()
    init = {target for target, _ in imports(SRC / "__init__.py")}
    assert "tsfmpc.controllers" not in init  # only under TYPE_CHECKING


def test_importing_the_package_warns_nothing(monkeypatch):
    for name in [m for m in sys.modules if m == "tsfmpc" or m.startswith("tsfmpc.")]:
        monkeypatch.delitem(sys.modules, name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.import_module("tsfmpc")


def test_importing_the_library_does_not_import_pyplot_or_choose_a_backend():
    """A notebook user's backend is theirs: only the command line picks one."""
    code = (
        "import sys\n"
        "import tsfmpc, tsfmpc.studies, tsfmpc.paper, tsfmpc.montecarlo\n"
        "print('matplotlib.pyplot' in sys.modules)\n"
    )
    assert python_prints(code) == ["False"]
    sources = sorted(SRC.rglob("*.py"))
    assert len(sources) > 20  # the check reads the library
    switching = [
        name
        for name, p in ((p.relative_to(SRC).as_posix(), p) for p in sources)
        if name != "cli/common.py" and "matplotlib.use(" in p.read_text()
    ]
    assert not switching, f"matplotlib.use( in {switching}"


def test_import_tsfmpc_imports_no_heavy_dependency():
    """`import tsfmpc` is light: each name's module is imported on first use."""
    heavy = ["scipy.interpolate", "matplotlib", "casadi", "rosbags", "mujoco"]
    code = (
        "import sys, tsfmpc\n"
        f"print([m for m in {heavy!r} if m in sys.modules])\n"
        "tsfmpc.simulate, tsfmpc.figure_eight  # first use imports them\n"
        "print('scipy.interpolate' in sys.modules)\n"
        "print(tsfmpc.plotting.animate.__name__)  # a submodule, on first use\n"
    )
    # the second line: the check sees the import when it happens
    assert python_prints(code) == ["[]", "True", "animate"]


def python_prints(code):
    """Return the lines a fresh interpreter running `code` prints."""
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return done.stdout.splitlines()


def test_each_public_name_is_declared_once_for_types_and_runtime():
    """__all__, the lazy table and the TYPE_CHECKING imports list the same names."""
    import tsfmpc

    tree = ast.parse((SRC / "__init__.py").read_text())
    typed = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for imp in node.body:
                typed.update({a.name: imp.module for a in imp.names})
    home = tsfmpc._HOME  # the table __getattr__ reads
    assert typed == home
    assert sorted(tsfmpc.__all__) == sorted([*home, "__version__"])
    for name in tsfmpc.__all__:
        assert getattr(tsfmpc, name) is not None
    assert set(tsfmpc.__all__) <= set(dir(tsfmpc))
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        tsfmpc.simulat  # noqa: B018
