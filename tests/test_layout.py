"""Module layout: the deprecated paths still work (and warn)."""

import importlib
import sys

import pytest


@pytest.mark.parametrize(
    ("old", "new"),
    [("tsfmpc.study", "tsfmpc.montecarlo"), ("tsfmpc.reproduce", "tsfmpc.paper")],
)
def test_deprecated_module_warns_and_reexports_the_same_objects(old, new, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)  # so that the import runs
    with pytest.warns(
        DeprecationWarning, match=f"{old} is deprecated; import from {new}"
    ):
        shim = importlib.import_module(old)
    current = importlib.import_module(new)
    assert shim.__all__
    for name in shim.__all__:
        assert getattr(shim, name) is getattr(current, name), name
    assert set(current.__all__) <= set(shim.__all__)
