"""Every public callable has a numpydoc docstring documenting all its parameters."""

import enum
import inspect

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import tsfmpc

PUBLIC = [
    getattr(tsfmpc, name)
    for name in tsfmpc.__all__
    if callable(getattr(tsfmpc, name))
    and not (
        inspect.isclass(getattr(tsfmpc, name))
        and (
            issubclass(getattr(tsfmpc, name), enum.Enum)
            or getattr(getattr(tsfmpc, name), "_is_protocol", False)
        )
    )
]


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
