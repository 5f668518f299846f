"""Every public callable has a numpydoc docstring documenting all its parameters."""

import enum
import importlib
import inspect

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import tsfmpc

# the package and the modules imported explicitly
MODULES = [
    tsfmpc,
    *(
        importlib.import_module(f"tsfmpc.{name}")
        for name in (
            "montecarlo",
            "metrics",
            "polyline",
            "controllers.mppi",
            "controllers.pure_pursuit",
            "paper",
            "studies",
            "studies.mismatch",
            "plotting",
            "plotting.studies",
            "plotting.paper",
            "physics",
        )
    ),
]


def documentable(obj):
    return callable(obj) and not (
        inspect.isclass(obj)
        and (issubclass(obj, enum.Enum) or getattr(obj, "_is_protocol", False))
    )


PUBLIC = list(
    {
        id(obj): obj
        for module in MODULES
        for obj in (getattr(module, name) for name in module.__all__)
        if documentable(obj)
    }.values()
)


def names(section):
    return {n.strip().lstrip("*") for item in section for n in item.name.split(",")}


@pytest.mark.parametrize("obj", PUBLIC, ids=lambda o: o.__name__)
def test_public_parameters_documented(obj):
    assert obj.__doc__, f"{obj.__name__} has no docstring"
    summary = obj.__doc__.strip().splitlines()[0]
    assert summary.endswith("."), f"{obj.__name__}: summary {summary!r}"
    assert len(summary) < 80, f"{obj.__name__}: summary {summary!r}"
    if inspect.isclass(obj):
        doc = ClassDoc(obj)
        documented = names(doc["Parameters"]) | names(doc["Attributes"])
    else:
        doc = FunctionDoc(obj)
        documented = names(doc["Parameters"])
    try:
        params = list(inspect.signature(obj).parameters)
    except ValueError:  # a Protocol without a signature
        return
    missing = [
        p for p in params if p not in documented and p not in ("self", "args", "kwargs")
    ]
    assert not missing, f"{obj.__name__}: undocumented parameters {missing}"
