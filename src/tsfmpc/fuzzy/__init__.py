"""A vectorized Mamdani fuzzy inference engine (the engine lives in `engine`).

``tsfmpc.fuzzy`` is the import path; see :mod:`tsfmpc.fuzzy.engine`.
"""

from .engine import (
    FuzzyOutput,
    Mamdani,
    MembershipFunction,
    Rule,
    Variable,
    gaussian,
    trapezoidal,
    triangular,
)

__all__ = [
    "FuzzyOutput",
    "Mamdani",
    "MembershipFunction",
    "Rule",
    "Variable",
    "gaussian",
    "trapezoidal",
    "triangular",
]
