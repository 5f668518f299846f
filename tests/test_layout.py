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


def module_level_imports(path):
    """Yield (module, names) imported at module level."""
    tree = ast.parse(path.read_text())
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            yield target, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, []


MODULES = {module_name(p): p for p in SRC.rglob("*.py")}


def graph():
    edges = {}
    for name, path in MODULES.items():
        targets = set()
        for target, names in module_level_imports(path):
            # `from . import x` may name a submodule
            for candidate in (target, *(f"{target}.{n}" for n in names)):
                if candidate in MODULES and candidate != name:
                    targets.add(candidate)
        edges[name] = targets
    return edges


def test_no_import_cycle():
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
        for target, names in module_level_imports(path)
        for imported in names
        if imported.startswith("_")
        and not imported.startswith("__")
        and target.startswith("tsfmpc")
    ]
    assert not offences, offences


DEPRECATED = {
    "tsfmpc.trajectories": ("tsfmpc.references", "figure_eight"),
    "tsfmpc.tsmpc": ("tsfmpc.controllers.taylor", "TaylorMPC"),
    "tsfmpc.compensator": ("tsfmpc.controllers.tsfmpc", "TSFMPC"),
    "tsfmpc.lookahead": ("tsfmpc.controllers.lookahead", "LookaheadTaylorMPC"),
    "tsfmpc.baselines": ("tsfmpc.controllers.baselines", "Kanayama"),
    "tsfmpc.sampled": ("tsfmpc.controllers.taylor", "SampledTaylorMPC"),
    "tsfmpc.limits": ("tsfmpc.simulation.limits", "ActuatorLimits"),
    "tsfmpc.study": ("tsfmpc.montecarlo", "monte_carlo"),
    "tsfmpc.reproduce": ("tsfmpc.paper", "reproduce"),
}


@pytest.mark.parametrize(("old", "new"), DEPRECATED.items())
def test_old_module_paths_warn_and_re_export(old, new, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=new[0].replace(".", r"\.")):
        module = importlib.import_module(old)
    assert getattr(module, new[1]) is getattr(importlib.import_module(new[0]), new[1])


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
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout
    assert out.strip() == "False"
    sources = sorted(SRC.rglob("*.py"))
    assert len(sources) > 20  # the check reads the library
    switching = [
        name
        for name, p in ((p.relative_to(SRC).as_posix(), p) for p in sources)
        if name != "cli/common.py" and "matplotlib.use(" in p.read_text()
    ]
    assert not switching, f"matplotlib.use( in {switching}"
