"""Examples are tests: each script runs headless and does what it says."""

import json
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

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


def test_cli_bad_argument_exits_2(capsys):
    from tsfmpc.cli import main

    assert main(["simulate", "--h", "-1", "--t-final", "1"]) == 2
    assert "`h` must be positive" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--reference", "spiral"])
    assert info.value.code == 2


@pytest.mark.parametrize("controller", ["tsmpc", "tsfmpc", "kanayama", "lqr"])
def test_cli_simulate_every_controller(controller, tmp_path, capsys):
    from tsfmpc.cli import main

    args = ["simulate", "--controller", controller, "--t-final", "2", "--dt", "0.01"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rmse_position_m"] < 0.5  # 2 m away at the start, closing in
    assert (tmp_path / "result.npz").exists()
    assert (tmp_path / "path.png").exists()


def test_the_command_line_says_what_is_wrong(tmp_path, capsys):
    from tsfmpc.cli import main

    with pytest.raises(SystemExit) as shown:
        main(["--version"])
    assert shown.value.code == 0
    assert capsys.readouterr().out.startswith("tsfmpc ")
    with pytest.raises(SystemExit) as refused:
        main(["study", "basin", "--n", "0"])
    assert refused.value.code == 2
    assert "--n: must be a positive integer, got 0" in capsys.readouterr().err
    # a wiring fault diverges: a message and exit 1, not a traceback
    assert main(["simulate", "--kv", "-1", "--t-final", "2", "--dt", "0.01"]) == 1
    assert "diverged" in capsys.readouterr().err
    blocked = tmp_path / "a-file"
    blocked.write_text("not a folder")
    out = ["--out", str(blocked / "sub")]
    assert main(["simulate", "--t-final", "0.1", "--dt", "0.01", *out]) == 2
    assert "tsfmpc: error:" in capsys.readouterr().err
    assert main(["reproduce", "--quick", "--dt", "0.05"]) == 2
    assert "`--dt` does not apply with `--quick`" in capsys.readouterr().err


def test_plotting_is_there_on_first_use():
    import tsfmpc

    assert callable(tsfmpc.plotting.plot_path)
