"""Module layout: the deprecated paths still work (and warn); imports stay light."""

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "tsfmpc"


@pytest.mark.parametrize(
    ("old", "new"),
    [("tsfmpc.study", "tsfmpc.montecarlo"), ("tsfmpc.reproduce", "tsfmpc.paper")],
)
def test_deprecated_module_warns_and_reexports_the_same_objects(old, new, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)  # so that the import runs
    with pytest.warns(
        DeprecationWarning, match=re.escape(f"{old} is deprecated; import from {new}")
    ):
        shim = importlib.import_module(old)
    current = importlib.import_module(new)
    assert shim.__all__
    for name in shim.__all__:
        assert getattr(shim, name) is getattr(current, name), name
    assert set(current.__all__) <= set(shim.__all__)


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
        if name != "cli.py" and "matplotlib.use(" in p.read_text()
    ]
    assert not switching, f"matplotlib.use( in {switching}"
