"""Examples are tests: each script runs headless and does what it says."""

import json
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

from tsfmpc.cli.controllers import CONTROLLERS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_and_saves_figures(path, tmp_path):
    namespace = runpy.run_path(str(path))
    namespace["main"](tmp_path)
    assert list(tmp_path.glob("*.png")), "the example saved no figure"


def test_readme_usage_runs_as_written():
    text = (ROOT / "README.md").read_text()
    code = text.split("## Usage", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout
    assert "steady-state position RMSE: 7.71e-04 m" in out
    assert "(1001, 100, 3)" in out


def test_readme_first_example_runs_as_written(tmp_path):
    text = (ROOT / "README.md").read_text()
    block = text.split("## A first example", 1)[1].split("```python", 1)[1]
    out = subprocess.run(
        [sys.executable, "-c", block.split("```", 1)[0]],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
        cwd=tmp_path,
    ).stdout
    # the whole run from 20 cm off, transient included (printed by the example)
    assert out.strip() == "position RMSE 0.026 m over 41.3 s"
    assert not list(tmp_path.iterdir())  # it writes nothing


@pytest.mark.parametrize("controller", list(CONTROLLERS))  # every name the CLI has
def test_cli_simulate_every_controller(controller, tmp_path, capsys):
    from tsfmpc.cli import main

    args = ["simulate", "--controller", controller, "--t-final", "2", "--dt", "0.01"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rmse_position_m"] < 0.5  # 2 m away at the start, closing in
    assert (tmp_path / "result.npz").exists()
    assert (tmp_path / "path.png").exists()
