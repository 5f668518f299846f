"""The documentation site: its pages exist and its gallery holds every figure.

The site itself is built by CI (`.ci/run`: ``mkdocs build --strict``, warnings
as errors); these checks need no MkDocs.
"""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _nav_pages():
    text = (ROOT / "mkdocs.yml").read_text()
    nav = text.split("\nnav:\n", 1)[1]
    return re.findall(r":\s+(\S+\.md)\s*$", nav, re.M)


def test_every_page_of_the_nav_exists_and_every_page_is_in_it():
    pages = _nav_pages()
    assert len(pages) == len(set(pages))
    for page in pages:
        assert (DOCS / page).is_file(), page
    on_disk = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    assert on_disk == set(pages)


def test_the_gallery_holds_every_figure():
    shown = set(
        re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", (DOCS / "gallery.md").read_text())
    )
    figures = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.png")}
    assert figures, "no figure committed under docs/"
    assert shown == figures


def test_the_guide_snippets_run(tmp_path):
    """Every Python block of the getting-started and references pages runs."""
    for page in ("getting_started.md", "references.md"):
        text = (DOCS / page).read_text()
        blocks = re.findall(r"```python\n(.*?)```", text, re.S)
        assert blocks, page
        for code in blocks:
            subprocess.run(
                [sys.executable, "-W", "error", "-c", code],
                check=True,
                cwd=tmp_path,
                timeout=300,
                capture_output=True,
            )
    assert (tmp_path / "run.gif").is_file()


def test_the_readme_links_the_site():
    readme = (ROOT / "README.md").read_text()
    assert "mkdocs build --strict" in readme
    assert "docs/index.md" in readme
