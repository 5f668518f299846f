"""The command line refuses every wrong invocation in one line, with the right code.

Each case runs ``tsfmpc`` in a subprocess (so that the exit code and stderr
are what a user sees): exit 2 for a usage error, 1 for a run that failed, a
single line on stderr that names the flag, and no traceback unless --debug.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SHORT = ["--t-final", "0.2", "--dt", "0.01"]  # a simulation of 20 steps
#: A run that diverges: the paper's law with the drive reversed.
DIVERGING = ["simulate", "--controller", "tsmpc", "--kv", "-1", "--t-final", "2",
             "--dt", "0.01"]  # fmt: skip

#: (arguments, exit code, text the one-line message must hold)
WRONG = [
    (["simulate", "--dt", "-1"], 2, "argument --dt: must be a number > 0"),
    (["simulate", "--dt", "abc"], 2, "argument --dt: expected a number > 0"),
    (["simulate", "--t-final", "nan"], 2, "argument --t-final"),
    (["simulate", "--t-final", "0"], 2, "argument --t-final"),
    (["simulate", "--h", "-0.1"], 2, "argument --h"),
    (["simulate", "--controller", "lqr", "--h", "0.2"], 2, "`--h` does not apply"),
    (["simulate", "--kv", "0"], 2, "argument --kv: must be a finite nonzero"),
    (["simulate", "--komega", "inf"], 2, "argument --komega"),
    (["simulate", "--noise", "-1"], 2, "argument --noise"),
    (["simulate", "--seed", "-3"], 2, "argument --seed: must be an integer >= 0"),
    (["simulate", "--q0", "0", "1"], 2, "argument --q0"),
    (["simulate", "--q0", "0", "1", "nan"], 2, "argument --q0"),
    (["simulate", "--reference", "spiral"], 2, "argument --reference"),
    (["simulate", *SHORT, "--t-start", "5"], 2, "`--t-start` must be below"),
    (["simulate", *SHORT, "--control-period", "0.015"], 2, "`--control-period`"),
    (["simulate", "--control-period", "-1"], 2, "argument --control-period"),
    (["simulate", *SHORT, "--out", "{file}"], 2, "`--out`"),
    (["simulate", *SHORT, "--out", "{file}/sub"], 2, "`--out`"),
    (["simulate", *SHORT, "--animate", "{tmp}/a.png"], 2, "`--animate` must end"),
    (["simulate", *SHORT, "--animate", "{file}/a.gif"], 2, "`--animate`"),
    (DIVERGING, 1, "diverged"),
    (["simulate", "--bogus"], 2, "--bogus (see tsfmpc simulate --help)"),
    (["simulate", "--t-final", "1e6"], 2, "give `--t-final` "),
    (["simulate", "--controller", "kanayama", "--h", "1"], 2, "`--h` does not"),
    (["simulate", "--controller", "pid"], 2, "argument --controller"),
    (["study", "basin", "--bogus"], 2, "(see tsfmpc study --help)"),
    (["reproduce", "--quick", "--dt", "0.05"], 2, "`--dt` does not apply"),
    (["reproduce", "--quick", "--out", "{file}"], 2, "`--out`"),
    (["reproduce", "--quick", "--out", "/proc/x"], 2, "`--out` /proc/x"),
    (["reproduce", "--h", "0"], 2, "argument --h"),
    (["study", "basin", "--quick", "--n", "10"], 2, "`--n` does not apply"),
    (["study", "basin", "--n", "0"], 2, "argument --n: must be a positive integer"),
    (["study", "basin", "--n", "-5"], 2, "argument --n"),
    (["study", "noise", "--n", "-2"], 2, "argument --n"),
    (["study", "basin", "--seed", "-3"], 2, "argument --seed"),
    (["study", "basin", "--workers", "0"], 2, "argument --workers"),
    (["study", "sampling", "--seed", "3"], 2, "`--seed` does not apply"),
    (["study", "sampling", "--n", "3"], 2, "`--n` does not apply"),
    (["study", "noise", "--workers", "2"], 2, "`--workers` does not apply"),
    (["study", "basin", "--workers", "2", "--scheduler", "x:1"], 2, "exclude"),
    (["study", "basin", "--quick", "--out", "{file}"], 2, "`--out`"),
    (["study", "nothing"], 2, "argument name: invalid choice"),
    (["evaluate", "{tmp}/no-bag"], 2, "does not exist"),
    (["evaluate", "{tmp}/no-bag", "--accel-max", "-1"], 2, "argument --accel-max"),
    (["evaluate", "{tmp}/no-bag", "--out", "{file}"], 2, "`--out`"),
    (["track", "{tmp}/no-bag", "--out", "{tmp}/o", "--rate", "0"], 2, "--rate"),
    (["track", "{tmp}/no-bag", "--out", "{file}"], 2, "never replaces a file with"),
    (["track", "{tmp}/no-bag"], 2, "the following arguments are required: --out"),
    (["track", "{tmp}/no-bag", "--out", "{tmp}/o", "--controller", "x"], 2, "x'"),
    ([], 2, "usage: tsfmpc"),
]


def _tsfmpc(args, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "tsfmpc", *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        env=env,
    )


@pytest.fixture
def blocked(tmp_path):
    """Return a file where a folder is expected."""
    path = tmp_path / "a-file"
    path.write_text("not a folder")
    return path


def test_at_least_25_wrong_invocations():
    assert len(WRONG) >= 25


@pytest.mark.parametrize(
    ("args", "code", "message"), WRONG, ids=[" ".join(w[0]) or "-" for w in WRONG]
)
def test_a_wrong_invocation_fails_in_one_line(args, code, message, tmp_path, blocked):
    args = [a.format(file=blocked, tmp=tmp_path) for a in args]
    done = _tsfmpc(args, tmp_path)
    assert done.returncode == code, done.stderr
    assert message in done.stderr
    assert "Traceback" not in done.stderr
    if args:  # the bare command prints its help
        lines = [line for line in done.stderr.splitlines() if line.strip()]
        assert len(lines) == 1, done.stderr
        assert lines[0].startswith("tsfmpc")
    assert done.stdout == "" or code == 1  # a failed run may print before failing
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]  # nothing written


def test_debug_shows_the_traceback(tmp_path):
    done = _tsfmpc(["--debug", *DIVERGING], tmp_path)
    assert done.returncode == 1
    assert "Traceback" in done.stderr
    assert "SimulationError" in done.stderr or "diverged" in done.stderr


def test_help_and_version_exit_0(tmp_path):
    from tsfmpc import __version__

    done = _tsfmpc(["--version"], tmp_path)
    assert (done.returncode, done.stdout) == (0, f"tsfmpc {__version__}\n")
    helped = _tsfmpc(["simulate", "--help"], tmp_path)
    assert helped.returncode == 0
    text = " ".join(helped.stdout.split())  # argparse wraps lines
    assert "duration [s] (default: 20.0)" in text
    assert "initial pose [m m rad]" in text


def test_metrics_json_is_labelled(tmp_path):
    from tsfmpc.cli import main

    assert main(["simulate", *SHORT, "--out", str(tmp_path / "run")]) == 0
    report = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert set(report) >= {"rmse_e_x_m", "rmse_e_y_m", "rmse_e_theta_rad"}
    assert all(not isinstance(v, list) for v in report.values())
    names = sorted(p.name for p in (tmp_path / "run").iterdir())
    assert names == [
        "errors.png",
        "inputs.png",
        "manifest.json",  # what --overwrite knows the folder by
        "metrics.json",
        "path.png",
        "result.npz",
    ]


def test_simulate_animates(tmp_path):
    from PIL import Image

    from tsfmpc.cli import main

    gif = tmp_path / "new" / "run.gif"
    args = ["simulate", "--t-final", "1", "--dt", "0.01", "--animate", str(gif)]
    assert main(args) == 0
    with Image.open(gif) as image:
        assert image.n_frames == 100  # 101 samples, 100 frames by default
        assert image.size == (400, 400)


def test_the_run_is_not_started_when_its_output_is_blocked(blocked, tmp_path):
    """The output path is checked before the 200 000-step simulation, not after."""
    done = _tsfmpc(["simulate", "--t-final", "200", "--out", str(blocked)], tmp_path)
    assert done.returncode == 2
    assert done.stdout == ""  # no metrics printed: the run never started


def test_examples_create_their_output_folder(tmp_path):
    import runpy

    root = Path(__file__).resolve().parents[1]
    namespace = runpy.run_path(str(root / "examples" / "turtlebot3.py"))
    namespace["main"](tmp_path / "not" / "yet")
    assert list((tmp_path / "not" / "yet").glob("*.png"))


@pytest.mark.parametrize("command", ["reproduce", "study", "simulate", "track"])
def test_help_states_each_default_once(command, tmp_path):
    from tsfmpc.cli import COMMANDS

    assert command in COMMANDS
    helped = _tsfmpc([command, "--help"], tmp_path)
    assert helped.returncode == 0
    # one entry per option: argparse starts each at two spaces and a dash
    text = " ".join(helped.stdout.split())
    entries = text.split(" --")[1:]
    assert entries
    for entry in entries:
        assert entry.count("default") <= 1, entry
    assert "(default: None)" not in text
    assert "(default: False)" not in text


def test_the_registry_serves_both_commands_and_their_help(tmp_path):
    from tsfmpc.cli.common import UsageError
    from tsfmpc.cli.controllers import CONTROLLERS, build

    for command in ("simulate", "track"):
        text = _tsfmpc([command, "--help"], tmp_path).stdout
        for name, choice in CONTROLLERS.items():
            assert name in text.split("controllers (--controller):")[1]
            if choice.h is None:
                with pytest.raises(UsageError, match=f"does not apply to the {name}"):
                    build(name, 0.5, None)
            else:
                assert build(name, None, 0.02).h == choice.h
                assert build(name, 0.5, 0.02).h == 0.5


def test_the_straight_line_warning_names_the_controller_that_fixes_it(tmp_path):
    args = ["simulate", "--reference", "line", "--t-final", "10", "--dt", "0.01"]
    done = _tsfmpc([*args, "--controller", "tsmpc"], tmp_path)  # the paper's law
    assert done.returncode == 0
    assert "`--controller lookahead`" in done.stderr
    for fixed_by in (["--controller", "lookahead"], []):  # the default fixes it too
        fixed = _tsfmpc([*args, *fixed_by], tmp_path)
        assert "warning" not in fixed.stderr
        assert json.loads(fixed.stdout)["rmse_position_m"] < 0.01  # vs 2 m above


#: (arguments, whether Ctrl-C reaches the whole process group, as from a
#: terminal, or only the command's process, as from `kill -INT`)
INTERRUPTED = [
    (["study", "basin", "--quick", "--workers", "2"], True),
    (["study", "basin", "--quick", "--workers", "2"], False),
    (["study", "basin", "--quick", "--workers", "1"], True),
    (["reproduce", "--quick"], True),
]


@pytest.mark.slow
@pytest.mark.parametrize(("args", "group"), INTERRUPTED)
def test_ctrl_c_is_one_line_and_exit_130(args, group, tmp_path):
    """SIGINT sent to a real run, once it has started: no worker traceback."""
    import signal

    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "tsfmpc", *args, "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env=env,
        start_new_session=True,  # its own process group, as a shell's job
        # Ctrl-C's default action, as a terminal's job has it: a suite started as
        # a background job (no job control) inherits SIGINT ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        first = proc.stderr.readline()  # the first progress line: work is running
        assert first.startswith("[tsfmpc] [1/"), first
        if group:
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    said = [line for line in err.splitlines() if line and not line.startswith("[")]
    assert len(said) == 1, err
    assert said[0].startswith("tsfmpc: interrupted")
    with pytest.raises(ProcessLookupError):  # no worker outlives the command
        os.killpg(proc.pid, 0)
