"""The symbolic derivation behind docs/theory.md holds (needs sympy)."""

import runpy
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_symbolic_derivation_holds(capsys):
    import sympy  # noqa: F401  (the dev extra, installed in CI: a failure, not a skip)

    runpy.run_path(str(DOCS / "derivation.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "FAIL" not in out
    assert "identities hold" in out
