"""Doctest collection: skip the deprecated module paths (importing one warns)."""

from pathlib import Path

collect_ignore = [
    str(path.relative_to(Path(__file__).parent))
    for path in Path(__file__).parent.glob("tsfmpc/*.py")
    if "moved(__name__" in path.read_text()
]
